"""The paper's experiments, one module each: a typed config and a pure ``run_*`` function."""
