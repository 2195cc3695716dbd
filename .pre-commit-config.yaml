# pre-commit (https://pre-commit.com): `pip install pre-commit && pre-commit install` runs these before each commit,
# the same lint as .ci/run (ruff.toml)
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff
