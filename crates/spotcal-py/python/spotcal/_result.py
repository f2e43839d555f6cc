"""Frozen results whose ``to_dict()`` is the command's JSON output."""

from __future__ import annotations

import copy
import json
from typing import Any, Dict

import numpy as np


def _is_rigid(v: Any) -> bool:
    return isinstance(v, dict) and "rotation" in v and "translation" in v


def rigid_to_matrix(v: Dict[str, Any]) -> "np.ndarray[Any, Any]":
    """A ``{"rotation": [[3x3]], "translation": [3]}`` transform as a 4x4 array."""
    m = np.eye(4)
    m[:3, :3] = np.asarray(v["rotation"], dtype=float)
    m[:3, 3] = np.asarray(v["translation"], dtype=float)
    return m


class Result:
    """A command's result: frozen, its fields as attributes.

    Fields named ``a_from_b`` that hold a rigid transform read as 4x4 numpy arrays (``p_a
    = T @ [p_b, 1]``); 3x3 matrices (homographies) as 3x3 arrays; everything else as in
    the JSON. ``to_dict()`` returns the command's JSON output (a deep copy).
    """

    __slots__ = ("_data",)

    def __init__(self, data: Dict[str, Any]) -> None:
        object.__setattr__(self, "_data", data)

    def __getattr__(self, name: str) -> Any:
        data = object.__getattribute__(self, "_data")
        if name.startswith("__") or name not in data:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}")
        v = data[name]
        if "_from_" in name and _is_rigid(v):
            return rigid_to_matrix(v)
        if "_from_" in name and isinstance(v, list) and len(v) == 3 and all(
            isinstance(r, list) and len(r) == 3 for r in v
        ):
            return np.asarray(v, dtype=float)
        return copy.deepcopy(v)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is frozen")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is frozen")

    def __dir__(self) -> Any:
        return sorted(set(object.__dir__(self)) | set(object.__getattribute__(self, "_data")))

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other.to_dict() == self.to_dict()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash(json.dumps(object.__getattribute__(self, "_data"), sort_keys=True))

    def to_dict(self) -> Dict[str, Any]:
        """The command's JSON output, as a dict."""
        return copy.deepcopy(object.__getattribute__(self, "_data"))

    def __repr__(self) -> str:
        data = object.__getattribute__(self, "_data")
        parts = []
        for k, v in data.items():
            if isinstance(v, (int, float, str, bool)) or v is None:
                parts.append(f"{k}={v!r}")
            elif isinstance(v, list):
                parts.append(f"{k}=[{len(v)} items]")
            else:
                parts.append(f"{k}=...")
        return f"{type(self).__name__}({', '.join(parts)})"
