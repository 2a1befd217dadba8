# The checks CI runs (.ci/run), from the tools of the environment you develop in (pip install -e ".[tests]"), so that
# a commit meets the same ruff and mypy versions: pip install pre-commit && pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy
        entry: mypy sb3_sbd sb3_sbd_zoo_hook.py
        language: system
        pass_filenames: false
        types: [python]
