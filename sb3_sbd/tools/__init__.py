"""The maintainer's tools: ``python -m sb3_sbd.tools.api_reference`` writes docs/api.md from the docstrings."""
