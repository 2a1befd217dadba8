"""``as_primitive``: a frozen primitive from whatever names or holds one (a path, a shipped name, a model)."""

from __future__ import annotations

import pathlib

from sb3_sbd.composition.frozen import FrozenPrimitive
from sb3_sbd.composition.shipped import load_primitive, shipped_primitives
from sb3_sbd.sac_sbd.sac_sbd import SACSBD


def as_primitive(primitive: str | pathlib.Path | SACSBD | FrozenPrimitive) -> FrozenPrimitive:
    """
    A ``FrozenPrimitive`` from a path (SACSBD zip or ``.npz``, read without running code from it, see
    :meth:`FrozenPrimitive.load`), the name of a shipped primitive (e.g. ``"jaco/pick-right"``, see
    :func:`sb3_sbd.shipped_primitives`; a string that names one is never read as a local file), a SACSBD model, or
    a frozen primitive.
    """
    if isinstance(primitive, FrozenPrimitive):
        return primitive
    if isinstance(primitive, SACSBD):
        return FrozenPrimitive.from_model(primitive)
    if isinstance(primitive, (str, pathlib.Path)):
        # A name of a shipped primitive always means the shipped file, even where a local file has that name.
        if isinstance(primitive, str) and primitive in shipped_primitives():
            return load_primitive(primitive)
        return FrozenPrimitive.load(primitive)
    raise TypeError(
        f"Cannot make a primitive from {type(primitive).__name__}: give a path, a SACSBD model or a FrozenPrimitive"
    )
