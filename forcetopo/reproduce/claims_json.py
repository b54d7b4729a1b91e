"""``claims.json``: the evaluated claims written atomically as strict JSON and read back."""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .._atomic import write_text_atomically
from ..ensemble.layout import CLAIMS_JSON
from ..errors import InputError
from .claims_context import Claim
from .verdicts import SIGNIFICANCE, VERDICTS

__all__ = ["CLAIMS_FORMAT", "CLAIMS_VERSION", "jsonable", "write_claims_json", "read_claims_json"]

CLAIMS_FORMAT = "forcetopo-claims"
CLAIMS_VERSION = "1.1"


def jsonable(value: Any) -> Any:
    """``value`` with NaN and infinities as None and NumPy scalars as Python numbers, dict keys
    as strings: what strict JSON (``allow_nan=False``) can write."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_claims_json(claims: Sequence[Claim], path: str | Path, *,
                      source: str = "") -> Path:
    """Write ``claims.json`` atomically (strict JSON: NaN becomes null)."""
    doc = {"format": CLAIMS_FORMAT, "format_version": CLAIMS_VERSION, "source": source,
           "significance": SIGNIFICANCE,
           "counts": {v: sum(c.verdict == v for c in claims) for v in VERDICTS},
           "claims": [jsonable(asdict(c)) for c in claims]}
    return write_text_atomically(Path(path), json.dumps(doc, indent=1, ensure_ascii=False,
                                                     allow_nan=False) + "\n")


def read_claims_json(path: str | Path) -> list[Claim]:
    """Read ``claims.json`` back (a file or a directory holding one)."""
    from ..errors import FormatError

    path = Path(path)
    if path.is_dir():
        path = path / CLAIMS_JSON
    if not path.exists():
        raise InputError(f"{str(path)!r} not found; run forcetopo reproduce (it writes it)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != CLAIMS_FORMAT:
            raise ValueError("not a claims file")
        claims = []
        for c in doc["claims"]:
            c = dict(c)
            for k in ("value", "error", "rho_systematic"):
                c[k] = math.nan if c.get(k) is None else float(c[k])
            claims.append(Claim(**c))
    except (ValueError, KeyError, TypeError) as exc:
        raise FormatError(f"{str(path)!r} is not a forcetopo claims file ({exc})") from None
    return claims
