site_name: arm_clac
site_description: Composite learning adaptive control of robot arms on MuJoCo, Pinocchio and Rerun
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
nav:
  - Home: index.md
  - Getting started:
      - Install and first run: getting-started/index.md
      - Commands at a glance: getting-started/commands.md
      - Stopping and failures: getting-started/stopping.md
  - Concepts:
      - The LRE and forgetting: concepts/lre-and-forgetting.md
      - The estimators: concepts/estimators.md
      - "Bounds: pd and oracle": concepts/bounds.md
      - The paper's Cases A–C: concepts/cases.md
      - What we found: concepts/findings.md
      - Regression forms: concepts/regression-forms.md
  - How-to guides:
      - Bring your own arm: how-to/bring-your-own-arm.md
      - Any arm out of the box: how-to/any-arm.md
      - Add an estimator: how-to/add-an-estimator.md
      - Plugins: how-to/plugins.md
      - Add a controller: how-to/add-a-controller.md
      - Use your own trajectory: how-to/your-own-trajectory.md
      - Design an exciting trajectory: how-to/excitation.md
      - Run a sweep (locally or on Ray): how-to/sweeps.md
      - View runs (also on a remote machine): how-to/view-runs.md
  - Reference:
      - Commands: reference/commands.md
      - Configuration: reference/config.md
      - Python API: reference/api.md
      - metrics.json: reference/metrics.md
      - Layout of the repository: reference/layout.md
      - How the docs are tested: reference/docs-tests.md
  - Results:
      - The shipped studies: results/studies.md
      - Case A study (generated): results/study_case_a/report.md
      - Noise study (generated): results/study_noise/report.md
      - Payload study (generated): results/study_payload/report.md
      - Tasks: results/tasks.md
      - Tasks study, two-link (generated): results/study_tasks/report.md
      - Tasks study, Panda pick-and-place (generated): results/study_tasks_panda_pick_and_place/report.md
      - Tasks study, Panda point-to-point (generated): results/study_tasks_panda_point_to_point/report.md
      - Tasks study, Panda intermittent (generated): results/study_tasks_panda_intermittent/report.md
      - Tasks study, Panda, small budget (generated): results/study_tasks_panda_quick/report.md
      - Scenarios: results/scenarios.md
  - Performance: performance.md
  - Architecture: ARCHITECTURE.md
  - Changelog: changelog.md
