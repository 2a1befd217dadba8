"""
What every layer of sb3-sbd uses: the latent convention (``latent_space``, the z-appending VecEnv ``latent_env``),
the observation normaliser, argument checks, safe reading of saved files and YAML, episodes, rendering, progress
and resumable checkpoints. Nothing here imports the rest of the package.
"""
