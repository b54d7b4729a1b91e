"""The registry of import formats is the one place a format is declared: each registered
format is a public importer of forcetopo.importers and forcetopo, and a sub-command of
``forcetopo import`` with its input flags."""

import argparse

import forcetopo
import forcetopo.importers as importers
from forcetopo.cli import importer as cli_importer
from forcetopo.importers.formats import IMPORT_FORMATS, import_format


def test_every_registered_format_is_public_and_a_subcommand():
    parser = argparse.ArgumentParser()
    cli_importer.add_parser(parser.add_subparsers())
    names = [fmt.name for fmt in IMPORT_FORMATS]
    assert list(cli_importer.FORMATS) == names
    for fmt in IMPORT_FORMATS:
        assert getattr(importers, fmt.function) is fmt.load()
        assert getattr(forcetopo, fmt.function) is fmt.load()
        assert fmt.function in importers.__all__ and fmt.function in forcetopo.__all__
        argv = ["import", fmt.name, "--out", "run.h5"]
        for flag in fmt.inputs:
            argv += [flag.flag, "in.txt"]
        args = parser.parse_args(argv)
        assert args.format == fmt.name
        assert [getattr(args, f.dest) for f in fmt.inputs] == [
            ["in.txt"] if f.many else "in.txt" for f in fmt.inputs]


def test_format_keywords_are_parsed_by_the_formats_module():
    lammps = import_format("lammps")
    args = argparse.Namespace(columns="id1=a,id2=b,fn=c", lammps_log=None, walls=None,
                              radius="2=0.7,1=0.5")
    keywords = lammps.keywords(args)
    assert keywords["columns"] == {"id1": "a", "id2": "b", "fn": "c"}
    assert keywords["script"] is None and keywords["walls"] is None
    assert keywords["radius"] == {1: 0.5, 2: 0.7}
