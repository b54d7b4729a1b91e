"""The one registry of import formats: what ``forcetopo import FORMAT`` offers and calls.

Each :class:`ImportFormat` names its public function (exported by :mod:`forcetopo.importers`
and by :mod:`forcetopo`), the module that defines it, and the command-line flags of its input
files and its own options; :mod:`forcetopo.cli.importer` builds ``forcetopo import``'s
sub-commands from it and calls ``function(*inputs, out, options=..., command=...,
progress=..., **keywords)``. A new format is one reader module and one entry here.

This module imports nothing heavy (named tuples, not dataclasses, which load ``inspect``):
``import forcetopo`` reads it for its lazy names.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, NamedTuple

__all__ = ["Flag", "ImportFormat", "IMPORT_FORMATS", "import_format"]


class Flag(NamedTuple):
    """A command-line flag of one format.

    Attributes
    ----------
    flag : str
        ``--atoms``; the parsed value is passed as the keyword ``flag[2:]`` with ``-`` as
        ``_`` unless ``keyword`` is given.
    metavar, help : str
        As for :meth:`argparse.ArgumentParser.add_argument` (``help`` "" : none).
    many : bool
        One or more values (``nargs="+"``).
    keyword : str
        The importer's keyword for an option (inputs are passed by position).
    parse : str
        Name of a function of the format's module that turns the flag's text into the
        keyword's value ("" : passed as given).
    """

    flag: str
    metavar: str
    help: str = ""
    many: bool = False
    keyword: str = ""
    parse: str = ""

    @property
    def dest(self) -> str:
        """The argparse destination of the flag."""
        return self.flag.lstrip("-").replace("-", "_")


class ImportFormat(NamedTuple):
    """One import format.

    Attributes
    ----------
    name : str
        The word after ``forcetopo import``.
    function : str
        The public importer, ``function(*inputs, out, *, options, command, progress, ...)``.
    module : str
        The module defining it.
    help : str
        One line for ``forcetopo import --help``.
    inputs : tuple of Flag
        The required input files, in the importer's order of arguments.
    options : tuple of Flag
        Optional flags of this format alone, passed as keywords.
    """

    name: str
    function: str
    module: str
    help: str
    inputs: tuple[Flag, ...]
    options: tuple[Flag, ...] = ()

    def load(self) -> Callable[..., Any]:
        """The importer function (imports its module)."""
        return getattr(importlib.import_module(self.module), self.function)

    def keywords(self, args: Any) -> dict[str, Any]:
        """The importer's format-specific keywords from parsed arguments."""
        module = importlib.import_module(self.module)
        out = {}
        for opt in self.options:
            value = getattr(args, opt.dest)
            out[opt.keyword or opt.dest] = getattr(module, opt.parse)(value) if opt.parse \
                else value
        return out


IMPORT_FORMATS: tuple[ImportFormat, ...] = (
    ImportFormat(
        "lammps", "import_lammps", "forcetopo.importers.lammps",
        "LAMMPS or LIGGGHTS dump custom (atoms) + dump local (contacts)",
        inputs=(
            Flag("--atoms", "DUMP", "dump custom file(s) with id type x y radius [vx vy "
                 "omegaz z]; several files are read in the order given (gzip'd is fine)",
                 many=True),
            Flag("--contacts", "DUMP", "dump local file(s) of the same timesteps", many=True),
        ),
        options=(
            Flag("--columns", "ROLE=COL,...", "contact columns by role: id1, id2, fn (signed "
                 "normal force) or fnx,fny[,fnz] (normal-force vector on id1), ft or "
                 "ftx,fty[,ftz]; default: from --lammps-log, else the names of docs/import.md",
                 parse="parse_columns"),
            Flag("--lammps-log", "LOG|INPUT", "the run's LAMMPS log (log.lammps) or input "
                 "script: the contact columns from its compute lines (property/local, "
                 "pair/local, LIGGGHTS pair/gran/local) and flat walls from its fix wall/gran "
                 "lines (their wall contacts from f_ID[1..4] with 'contacts')",
                 keyword="script"),
            Flag("--walls", "SPEC", "flat walls in fix wall/gran syntax, '[ID] xplane LO HI, "
                 "[ID] yplane LO HI' (NULL: no wall); with ID the atoms dump's f_ID[1..4] "
                 "columns are that fix's wall contacts"),
            Flag("--radius", "R|T=R,...", "radius of every atom (0.5) or per atom type "
                 "(1=0.5,2=0.7), in the dump's length unit, for an atoms dump without a "
                 "radius or diameter column (dump atom: id type xs ys zs)",
                 parse="parse_radius"),
        ),
    ),
    ImportFormat(
        "mercurydpm", "import_mercurydpm", "forcetopo.importers.mercurydpm",
        "MercuryDPM .data + .fstat",
        inputs=(Flag("--data", "NAME.data"), Flag("--fstat", "NAME.fstat")),
    ),
    ImportFormat(
        "table", "import_table", "forcetopo.importers.table",
        "particles.csv (id,x,y,r[,vx,vy,omega][,frame]) + contacts.csv (i,j,fn[,ft][,frame]; "
        "j < 0 a wall)",
        inputs=(Flag("--particles", "CSV"), Flag("--contacts", "CSV")),
    ),
)


def import_format(name: str) -> ImportFormat:
    """The registered format called ``name`` (KeyError if none)."""
    for fmt in IMPORT_FORMATS:
        if fmt.name == name:
            return fmt
    raise KeyError(name)
