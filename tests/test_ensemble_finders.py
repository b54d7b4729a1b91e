"""The finders of ensemble/layout.py, the one owner of file names: which run file holds the
snapshots of a directory, and which directories hold ensembles."""

from forcetopo.ensemble.layout import (EXPORTED_RUN_NAME, SUMMARY_H5, ensemble_dirs,
                                       first_run_file, run_files, summary_dirs)


def _touch(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"")
    return path


def test_run_files_are_ordered_by_index_not_by_name(tmp_path):
    for name in ("r0010.h5", "r0002.h5", "r10000.h5", "r0002.measures.h5", "x.h5"):
        _touch(tmp_path / name)
    assert [p.name for p in run_files(tmp_path)] == ["r0002.h5", "r0010.h5", "r10000.h5"]


def test_first_run_file_prefers_realization_0_then_the_lowest_then_an_export(tmp_path):
    assert first_run_file(tmp_path) is None
    _touch(tmp_path / EXPORTED_RUN_NAME)
    assert first_run_file(tmp_path).name == EXPORTED_RUN_NAME
    _touch(tmp_path / "r0007.h5")
    _touch(tmp_path / "r0003.h5")
    assert first_run_file(tmp_path).name == "r0003.h5"
    _touch(tmp_path / "r0000.h5")
    assert first_run_file(tmp_path).name == "r0000.h5"


def test_summary_dirs_walk_in_name_order_and_skip_hidden_ones(tmp_path):
    for rel in ("b", "a", "a/z", ".hidden"):
        _touch(tmp_path / rel / SUMMARY_H5)
    _touch(tmp_path / "c" / "r0000.h5")  # a directory without a summary
    found = [p.relative_to(tmp_path).as_posix() for p in summary_dirs(tmp_path)]
    assert found == ["a", "a/z", "b"]
    assert summary_dirs(tmp_path / "a") == [tmp_path / "a"]  # an ensemble directory itself
    every = [p.relative_to(tmp_path).as_posix() for p in ensemble_dirs(tmp_path)]
    assert every == [".hidden", "a", "a/z", "b"]  # every one, sorted by path
