site_name: imitation-env
site_description: The imitation game for emerging action categories (Jansen et al., 2003) as a PettingZoo environment
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - tools/griffe_sphinx_roles.py:SphinxRoles  # Sphinx roles as Markdown code
            # The docstrings are prose (reStructuredText-flavoured), not Google/NumPy sections:
            # render them as written, so that no section parser guesses at them.
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            heading_level: 2

nav:
  - Home: index.md
  - User guide:
      - MARL libraries: MARL.md
      - Failure modes: FAILURES.md
      - Design: DESIGN.md
  - Results:
      - Reproduction of the paper: REPRODUCTION.md
      - Findings: FINDINGS.md
      - Learned populations: LEARNED.md
      - Performance: PERFORMANCE.md
  - Environment: environment.md
  - API reference:
      - imitation_env: api/imitation_env.md
      - imitation_env.robot: api/robot.md
      - imitation_env.noise: api/noise.md
      - imitation_env.vision: api/vision.md
      - imitation_env.dtw: api/dtw.md
      - imitation_env.body: api/body.md
      - imitation_env.motions: api/motions.md
      - imitation_env.flat: api/flat.md
      - imitation_env.checks: api/checks.md
      - imitation_env.seeding: api/seeding.md
      - imitation_env.wrappers: api/wrappers.md
      - baselines.agents: api/baselines_agents.md
      - baselines.reproduction: api/baselines_reproduction.md
      - baselines.rl: api/baselines_rl.md
      - baselines.sweep: api/baselines_sweep.md
  - Changelog: changelog.md
