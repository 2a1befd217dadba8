"""
Measure the held-out diversity (:func:`sb3_sbd.analysis.diversity.held_out_diversity`) of model checkpoints or shipped
primitives, and print one JSON line each; ``--write-manifest`` stores the figures of shipped primitives in their
manifest entries (as ``ship`` does for the primitive it ships).

    python -m sb3_sbd measure_diversity --names ant/right ant/right-div0
    python -m sb3_sbd measure_diversity --env AntMoveRight-v0 --models logs/sac_sbd/AntMoveRight-v0_1/checkpoint_*_steps.zip
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence

import gymnasium as gym

from sb3_sbd.common.save_util import write_manifest_entry
from sb3_sbd.composition import shipped
from sb3_sbd.composition.frozen import FrozenPrimitive
from sb3_sbd.experiments.ship import held_out_entry


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_sbd measure_diversity", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--names", nargs="*", default=[], help="shipped primitives ('all': every shipped one)")
    parser.add_argument("--models", nargs="*", default=[], help="SACSBD model zips (checkpoints) of --env")
    parser.add_argument("--env", help="the env id of --models")
    parser.add_argument("--seed", type=int, default=0, help="seed of the measure (default 0, as ship's manifests)")
    parser.add_argument("--write-manifest", action="store_true", help="store the figures of --names in the manifest")
    args = parser.parse_args(argv)
    if args.models and not args.env:
        parser.error("--models needs --env")
    if not args.names and not args.models:
        parser.error("give --names or --models")
    names = shipped.shipped_primitives() if args.names == ["all"] else args.names
    for name in names:
        primitive = shipped.load_primitive(name)
        entry = dict(primitive.metadata["manifest"])
        figures = held_out_entry(primitive, gym.make(entry["env_id"], **entry["env_kwargs"]), args.seed)
        print(json.dumps({"name": name, **figures}), flush=True)
        if args.write_manifest:
            write_manifest_entry(shipped.MANIFEST, name, {**entry, "diversity": figures}, "primitive", "primitives")
    for path in args.models:
        figures = held_out_entry(FrozenPrimitive.load(path), gym.make(args.env), args.seed)
        print(json.dumps({"model": path, **figures}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
