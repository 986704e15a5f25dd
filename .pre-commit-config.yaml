# pre-commit (https://pre-commit.com): `pip install pre-commit && pre-commit install`
# runs the same checks as .ci/run before each commit.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
      - id: ruff-format
        args: [--check]
