"""
Place start states from a trained pick primitive, the reference's way (it saves the states of its trained SBD pick's
successful episodes, ``init_qpos_dir``): the primitive acts deterministically on the right-arm JacoPick-v0, each
episode with its own z ~ N(0, I), and every ``--every``-th held state of the second half of each successful episode
is kept (:func:`sb3_sbd.envs.jaco.place_starts.collect_start_states`)::

    python -m sb3_sbd.experiments.place_starts --primitive jaco2/pick-right --out place_starts_jaco2.npz

A bare ``--out`` file name is written to the package's ``assets/jaco``, where the place envs' ``start_states`` finds
it by name.
"""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

from sb3_sbd.composition.resolve import as_primitive
from sb3_sbd.envs.jaco.place_starts import Actor, PolicyMaker, arguments, collect_start_states, save_start_states


def primitive_policy(primitive: str | pathlib.Path, seed: int) -> PolicyMaker:
    """
    What gives each pick episode its policy: the primitive (a shipped name or a file) with a new z from the NumPy
    generator of ``seed`` (no z for a primitive without one).

    :raises ValueError: (when given the env) if the primitive's observation or action size is not the env's
    """
    pick = as_primitive(primitive)
    rng = np.random.default_rng(seed)

    def make(env: gym.Env) -> Callable[[], Actor]:
        obs_dim, action_dim = env.observation_space.shape[0], env.action_space.shape[0]  # type: ignore[index]
        if (pick.obs_dim, pick.action_dim) != (obs_dim, action_dim):
            raise ValueError(
                f"Primitive {primitive} takes observations of size {pick.obs_dim} and acts with {pick.action_dim} "
                f"values; the right-arm JacoPick-v0 has {obs_dim} and {action_dim}"
            )

        def episode() -> Actor:
            z = rng.standard_normal(pick.latent_dim)
            return lambda obs: pick.act(obs, z) if pick.latent_dim else pick.act(obs)

        return episode

    return make


def main(argv: Sequence[str] | None = None) -> None:
    parser = arguments(__doc__)
    parser.add_argument("--primitive", required=True, help="the pick primitive that acts, a shipped name or a file")
    args = parser.parse_args(argv)
    policy = primitive_policy(args.primitive, args.seed)
    qpos, model, successes = collect_start_states(args.episodes, args.seed, args.every, policy)
    out = save_start_states(args.out, qpos, model)
    print(f"Wrote {len(qpos)} held states from {successes}/{args.episodes} successful picks of {args.primitive} to {out}")


if __name__ == "__main__":
    main()
