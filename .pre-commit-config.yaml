# pre-commit install  -> ruff (lint, then format) on every commit; the same version as the test extra
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff
      - id: ruff-format
