# What .ci/run lints, before each commit: `pip install pre-commit && pre-commit install`.
# Local hooks run the project's own pinned tools from .venv (make install), so the versions are
# the ones CI uses; tests/test_pipeline_layer.py checks that these are the commands of .ci/run.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check .
        language: system
        pass_filenames: false
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check .
        language: system
        pass_filenames: false
        types: [python]
      - id: stage-graph
        name: stages.mk and dvc.yaml made from the stage graph
        entry: .venv/bin/python -m boostnet.pipeline.graph --check
        language: system
        pass_filenames: false
        always_run: true
