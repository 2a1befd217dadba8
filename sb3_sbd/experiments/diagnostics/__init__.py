"""
Diagnostics behind docs/results.md and docs/envs_jaco.md, run as ``python -m sb3_sbd <tool>`` (``--help`` lists
them): they read the envs' simulator state and goals, so they belong to these envs rather than to the library.
"""
