# pre-commit (https://pre-commit.com): `pip install pre-commit && pre-commit install` runs these before each commit,
# the same checks as .ci/run: the lint and the layout (ruff.toml) and the type check ([mypy] in setup.cfg)
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff
      - id: ruff-format
  - repo: local
    hooks:
      # mypy in the project's own environment (it reads the installed numpy, torch and pettingzoo)
      - id: mypy
        name: mypy
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
