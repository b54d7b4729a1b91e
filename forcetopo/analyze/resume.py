"""Per-file results of ``forcetopo analyze``, so that a stopped run resumes where it stopped.

Every file's :class:`~forcetopo.analyze.FileAnalysis` is written as soon as it is done, atomically,
to ``OUT/.partial/NAME.npz`` (numpy arrays and one JSON string of provenance; read with
``allow_pickle=False``). The provenance records what the result depends on: the input's path as
given, size and modification time, the centres file's likewise (``g2-disks`` with a centres
CSV), the thresholds, every option of :class:`~forcetopo.analyze.AnalyzeOptions`, where force
images were written and the forcetopo version. The same command run again takes a file's
result from there when all of these match and analyses it again otherwise; the combined
outputs (:func:`~forcetopo.analyze.write_results`) are then those of an undisturbed run, byte
for byte. Once they are written and no file failed, the directory is removed.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import zipfile

import numpy as np

from .._atomic import atomic_file
from .files import AnalyzeOptions, CurveRecord, DiskValues, FileAnalysis

__all__ = ["PARTIAL_DIR", "PartialResults", "provenance"]

#: Directory inside ``--out`` holding the per-file results of an unfinished run.
PARTIAL_DIR = ".partial"

_FORMAT = "forcetopo analyze file result 2"
_CURVE_ARRAYS = ("b0", "b1", "b1_raw", "foreground")
_DISK_ARRAYS = ("centers", "radii", "g2", "f_bar")


def _stat(path: str | None) -> dict | None:
    if path is None:
        return None
    try:
        st = os.stat(path)
    except OSError:
        return {"path": path, "missing": True}
    return {"path": path, "size": st.st_size, "mtime_ns": st.st_mtime_ns}


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    return repr(value)


def provenance(path: str, thresholds, options: AnalyzeOptions,
               images: tuple[str, str] | None = None) -> dict:
    """What the result of ``analyze_file(path, thresholds, options, images=images)``
    depends on, as a JSON-ready dict (a stored result is reused only if it matches).

    The input and the centres file (``{stem}`` filled in) are identified by path, size [bytes]
    and modification time [ns]: touching or replacing either makes the file be analysed again.
    """
    from .. import __version__
    from ..photo.pipeline import centers_file_for

    centers = options.photo.centers
    record = {
        "format": _FORMAT,
        "forcetopo": __version__,
        "input": _stat(path),
        "centers": _stat(centers_file_for(centers, path) if centers else None),
        "thresholds": [float(t) for t in np.asarray(thresholds, dtype=np.float64)],
        "options": dataclasses.asdict(options),
        "images": list(images) if images is not None else None,
    }
    return json.loads(json.dumps(record, default=_plain))  # as it reads back


def _pack(analysis: FileAnalysis, key: dict) -> dict:
    records = analysis.records
    meta = {
        "provenance": key, "path": analysis.path, "kind": analysis.kind,
        "mode": analysis.mode, "normalize": analysis.normalize,
        "statistic": analysis.statistic, "field": analysis.field,
        "field_reason": analysis.field_reason, "detection": analysis.detection,
        "warnings": list(analysis.warnings),
        "records": [{"snapshot": r.snapshot, "rho": r.rho, "n_disks": r.n_disks,
                     "normalization": r.normalization, "resolution": r.resolution,
                     "min_hole_area": int(r.curve.min_hole_area)} for r in records],
    }
    arrays = {"meta": np.array(json.dumps(meta)),
              "thresholds": np.stack([r.curve.thresholds for r in records])}
    for name in _CURVE_ARRAYS:
        arrays[name] = np.stack([getattr(r.curve, name) for r in records])
    if records and all(r.curve.b1_wrap is not None for r in records):
        arrays["b1_wrap"] = np.stack([r.curve.b1_wrap for r in records])
    if analysis.disks is not None:
        for name in _DISK_ARRAYS:
            arrays["disks_" + name] = getattr(analysis.disks, name)
    return arrays


def _unpack(data) -> tuple[dict, FileAnalysis]:
    from ..homology import BettiCurve

    meta = json.loads(str(data["meta"]))
    records = []
    for k, r in enumerate(meta["records"]):
        curve = BettiCurve(data["thresholds"][k], *(data[name][k] for name in _CURVE_ARRAYS),
                           r["min_hole_area"],
                           data["b1_wrap"][k] if "b1_wrap" in data.files else None)
        records.append(CurveRecord(curve=curve, snapshot=r["snapshot"], rho=r["rho"],
                                   n_disks=r["n_disks"], normalization=r["normalization"],
                                   resolution=r["resolution"]))
    disks = None
    if "disks_radii" in data.files:
        disks = DiskValues(*(data["disks_" + name] for name in _DISK_ARRAYS))
    analysis = FileAnalysis(path=meta["path"], kind=meta["kind"], mode=meta["mode"],
                            normalize=meta["normalize"], records=tuple(records), disks=disks,
                            statistic=meta["statistic"], field=meta.get("field"),
                            field_reason=meta.get("field_reason"),
                            detection=meta.get("detection"),
                            warnings=tuple(meta.get("warnings", ())))
    return meta["provenance"], analysis


class PartialResults:
    """The per-file results of the run writing into ``out`` (``out/.partial/NAME.npz``).

    Examples
    --------
    >>> partial = PartialResults("results")                              # doctest: +SKIP
    >>> key = provenance("a.png", thresholds, options)                   # doctest: +SKIP
    >>> analysis = (partial.load("a", key)                               # doctest: +SKIP
    ...             or analyze_file("a.png", thresholds, options))
    >>> partial.save("a", key, analysis)                                 # doctest: +SKIP
    """

    def __init__(self, out: str | os.PathLike) -> None:
        self.directory = os.path.join(os.fspath(out), PARTIAL_DIR)

    def _path(self, name: str) -> str:
        return os.path.join(self.directory, name + ".npz")

    def load(self, name: str, key: dict) -> FileAnalysis | None:
        """The stored result ``name`` if its provenance is ``key``; None if there is none,
        it differs, or the file cannot be read (it is then analysed again)."""
        try:
            with np.load(self._path(name), allow_pickle=False) as data:
                stored, analysis = _unpack(data)
        except (OSError, ValueError, KeyError, IndexError, TypeError, zipfile.BadZipFile):
            return None
        return analysis if stored == key else None

    def save(self, name: str, key: dict, analysis: FileAnalysis) -> None:
        """Store ``analysis`` as ``name`` with its provenance ``key``, atomically."""
        created = not os.path.isdir(self.directory)
        os.makedirs(self.directory, exist_ok=True)
        try:
            with atomic_file(self._path(name)) as f:
                np.savez(f, **_pack(analysis, key))
        except BaseException:
            if created:  # nothing of this run is left behind (a full disk)
                try:
                    os.rmdir(self.directory)
                except OSError:
                    pass
            raise

    def clear(self) -> None:
        """Remove the stored results (the run's outputs are complete)."""
        shutil.rmtree(self.directory, ignore_errors=True)
