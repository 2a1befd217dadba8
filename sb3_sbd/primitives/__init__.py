"""
Primitives: the frozen actor of a trained SACSBD model, in NumPy, for composition (``frozen``), the primitives
shipped with the package and their manifest (``shipped``), and ``as_primitive``, which makes a frozen primitive from
a path, a shipped name or a model (``resolve``). Import them from here.

The command that ships a trained run, ``python -m sb3_sbd ship`` (``sb3_sbd.primitives.ship``), is not imported
here: it evaluates the primitive with ``sb3_sbd.evaluation``, which imports this package.
"""

from sb3_sbd.primitives.frozen import FrozenPrimitive, InputNormalization
from sb3_sbd.primitives.resolve import as_primitive
from sb3_sbd.primitives.shipped import load_primitive, primitive_path, read_manifest, shipped_primitives

__all__ = [
    "FrozenPrimitive",
    "InputNormalization",
    "as_primitive",
    "load_primitive",
    "primitive_path",
    "read_manifest",
    "shipped_primitives",
]
