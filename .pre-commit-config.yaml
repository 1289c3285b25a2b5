# `pip install pre-commit && pre-commit install` runs these before every commit; CI runs the same
# two checks (`ruff check .`, `ruff format --check .`). Keep rev at the ruff version in use.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
      - id: ruff-format
