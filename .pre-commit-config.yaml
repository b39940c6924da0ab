# pre-commit hooks: the lint and type checks of .ci/run, with the pinned tools of requirements/dev.txt.
# Local hooks run the venv's tools (`source bringup_scripts/env.sh` first), so no hook is downloaded.
#   pip install pre-commit && pre-commit install && pre-commit install --hook-type commit-msg
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: doc-paths
        name: every path the docs name exists
        entry: python .ci/check_doc_paths.py
        language: system
        files: \.md$
        pass_filenames: false
      - id: no-history
        name: no commit hash, date or issue number in the docs and comments
        entry: python .ci/check_no_history.py
        language: system
        files: \.(md|py)$
        pass_filenames: false
      - id: generated-figures
        name: the docs' figures are the benchmarks' JSON
        entry: python benchmarks/render_results.py --check
        language: system
        files: (\.md|benchmarks/.*\.json)$
        pass_filenames: false
      - id: commit-subject
        name: the commit subject is at most 72 characters
        entry: python .ci/check_commit_subject.py
        language: system
        stages: [commit-msg]
        always_run: true
