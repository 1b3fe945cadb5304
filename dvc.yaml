# DVC pipeline: the same stages as the Makefile (README "Scaling out"). Optional: `pip install -e '.[dvc]'`.
#   make dvc-repro [ARGS="scale=ci"]   # params.yaml from conf/ (+ ARGS), then `dvc repro`
#   dvc exp run -S plant.c_f=0.12      # with `dvc config hydra.enabled true`: DVC composes conf/ + -S
# Every stage reads params.yaml (the composed, resolved Hydra config: `make params`), not conf/:
# `--config-dir . --config-name params`. Each stage lists the top-level config keys it reads
# (params), the sources it imports and its upstream artifacts (deps; tests/test_engines.py checks
# them against the imports, the same lists as the Makefile's). Artifacts stay in data/ and
# reports/ (paths.data_dir / paths.reports_dir must keep their defaults under DVC).
stages:
  simulate:
    cmd: python -m stages.simulate --config-dir . --config-name params
    params: [seed, plant, expert, simulate, scale]
    deps:
      - conf/scenario/${simulate.scenario}.yaml
      - boostnet/__init__.py
      - boostnet/controllers/__init__.py
      - boostnet/controllers/base.py
      - boostnet/controllers/fixed.py
      - boostnet/controllers/mpc.py
      - boostnet/dataset.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/plant.py
      - boostnet/scenario.py
      - boostnet/simulation.py
      - stages/__init__.py
      - stages/_common.py
      - stages/simulate.py
    outs:
      - data/simulate
  split:
    cmd: python -m stages.split --config-dir . --config-name params
    params: [seed, split, scale]
    deps:
      - data/simulate
      - boostnet/__init__.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/learning/__init__.py
      - boostnet/learning/scaling.py
      - boostnet/learning/split.py
      - boostnet/learning/trainbr.py
      - boostnet/plant.py
      - stages/__init__.py
      - stages/_common.py
      - stages/split.py
    outs:
      - data/split
  search:
    cmd: python -m stages.search --config-dir . --config-name params
    params: [seed, features, models, search, scale]
    deps:
      - data/split
      - boostnet/__init__.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/learning/__init__.py
      - boostnet/learning/mlp.py
      - boostnet/learning/network.py
      - boostnet/learning/scaling.py
      - boostnet/learning/search.py
      - boostnet/learning/trainbr.py
      - boostnet/plant.py
      - stages/__init__.py
      - stages/_common.py
      - stages/search.py
    outs:
      - data/search
  train:
    cmd: python -m stages.train --config-dir . --config-name params
    params: [seed, features, models, train, search, scale]
    deps:
      - data/split
      - data/search
      - boostnet/__init__.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/learning/__init__.py
      - boostnet/learning/mlp.py
      - boostnet/learning/network.py
      - boostnet/learning/scaling.py
      - boostnet/learning/search.py
      - boostnet/learning/trainbr.py
      - boostnet/plant.py
      - stages/__init__.py
      - stages/_common.py
      - stages/search.py
      - stages/train.py
    outs:
      - data/train
  evaluate:
    cmd: python -m stages.evaluate --config-dir . --config-name params
    params: [seed, plant, expert, controllers, evaluate, scale]
    deps:
      - data/train
      - conf/scenario
      - boostnet/__init__.py
      - boostnet/controllers/__init__.py
      - boostnet/controllers/ann.py
      - boostnet/controllers/base.py
      - boostnet/controllers/fixed.py
      - boostnet/controllers/mpc.py
      - boostnet/controllers/pi.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/learning/__init__.py
      - boostnet/learning/network.py
      - boostnet/learning/scaling.py
      - boostnet/learning/trainbr.py
      - boostnet/metrics.py
      - boostnet/plant.py
      - boostnet/scenario.py
      - boostnet/simulation.py
      - stages/__init__.py
      - stages/_common.py
      - stages/evaluate.py
    outs:
      - data/evaluate
  export:
    cmd: python -m stages.export --config-dir . --config-name params
    params: [seed, plant, train, export, evaluate, scale]
    deps:
      - data/train
      - data/split
      - conf/scenario
      - boostnet/__init__.py
      - boostnet/controllers/__init__.py
      - boostnet/controllers/ann.py
      - boostnet/controllers/base.py
      - boostnet/controllers/fixed.py
      - boostnet/controllers/mpc.py
      - boostnet/errors.py
      - boostnet/export
      - boostnet/artifact_io.py
      - boostnet/learning/__init__.py
      - boostnet/learning/network.py
      - boostnet/learning/scaling.py
      - boostnet/learning/trainbr.py
      - boostnet/metrics.py
      - boostnet/plant.py
      - boostnet/scenario.py
      - boostnet/simulation.py
      - stages/__init__.py
      - stages/_common.py
      - stages/export.py
    outs:
      - data/export
  report:
    cmd: python -m stages.report --config-dir . --config-name params
    params: [seed, report, train, plant, expert, scale]
    deps:
      - data/simulate
      - data/split
      - data/search
      - data/train
      - data/evaluate
      - boostnet/__init__.py
      - boostnet/controllers/__init__.py
      - boostnet/controllers/ann.py
      - boostnet/controllers/base.py
      - boostnet/controllers/fixed.py
      - boostnet/controllers/mpc.py
      - boostnet/dataset.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/learning/__init__.py
      - boostnet/learning/dagger.py
      - boostnet/learning/mlp.py
      - boostnet/learning/network.py
      - boostnet/learning/scaling.py
      - boostnet/learning/search.py
      - boostnet/learning/trainbr.py
      - boostnet/metrics.py
      - boostnet/plant.py
      - boostnet/report
      - boostnet/scenario.py
      - boostnet/simulation.py
      - stages/__init__.py
      - stages/_common.py
      - stages/report.py
    outs:
      - reports/report.md
      - reports/report.html
      - reports/figures:
          persist: true       # `make bench` adds decision_cost.png here; the report includes it
    metrics:
      - reports/metrics.json:
          cache: false
  plots:
    cmd: python -m stages.collect data_dir=data out=reports/plots
    deps:
      - data/search
      - data/train
      - data/evaluate
      - boostnet/__init__.py
      - boostnet/errors.py
      - boostnet/artifact_io.py
      - boostnet/plant.py
      - boostnet/sweep.py
      - stages/__init__.py
      - stages/_common.py
      - stages/collect.py
    outs:
      - reports/plots:        # shown through the plot definitions below
          cache: false

# `dvc plots show` / `dvc plots diff` (CSV written by the plots stage; the report's PNG figures too).
plots:
  - reports/plots/search.csv:
      title: Grid search - validation accuracy (mean over seeds) vs hidden size
      x: hidden
      y: [br_val_accuracy, mlp_val_accuracy]
  - reports/plots/br_history.csv:
      title: trainbr - data MSE per epoch
      x: epoch
      y: mse
  - reports/plots/traces_paper_normal.csv:
      title: paper_normal (Fig. 7) - output voltage (V)
      x: t_s
      y: [mpc, ann_br, ann_mlp, pi_tuned]
  - reports/plots/traces_paper_load_double.csv:
      title: paper_load_double (Fig. 9) - output voltage (V)
      x: t_s
      y: [mpc, ann_br, ann_mlp, pi_tuned]
  - iae:
      title: IAE per controller and scenario (V s, summed over the segments)
      template: bar_horizontal
      x: iae_vs
      y:
        reports/plots/evaluate.csv: label
  - reports/figures
