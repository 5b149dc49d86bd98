# python evaluate.py: a trained classifier and the scene pipeline against labelled data.
# With neither test= nor real=, the checkpoint is scored on a freshly generated test split of its
# own recipe and on generated scenes, so it runs on a fresh machine.
defaults:
  - _self_
  - scene_pipeline: default  # the pipeline's parameters (and lengths=kinect|laser)
  - override hydra/job_logging: disabled

checkpoint: default   # the shipped model, a training run's folder, or geometric
rejector: beside      # open-set rejector (model.openset): beside = the checkpoint folder's
                      # rejector.json if it has one; null: none; or a rejector.json path
symmetric: true       # average the net over its 8 symmetries about up (model.symmetry)
test: null            # synthetic split(s): DIR/test.npz, or a list
real: null            # manifest(s) in ../shared/real/README.md's format, or a list
sweep: null           # a training sweep's folder (multirun/train/...): compare its runs
earlier: null         # with sweep=: an earlier comparison.csv of the same study; its rows for
                      # runs this sweep folder lacks are kept as they were measured
study:                # with sweep=: what each finished run is measured on besides its test split
  corruption_size: 0  # test shapes under benchmarks.robustness' suite (0: not measured)
  corruption_families: null  # the suite's families to run, e.g. [occlusion]; null: all
  open_set_size: 0    # shapes for benchmarks.open_set's AUROC over the negative families (0: not)
  open_set_per_family: 30
  open_set_score: mahalanobis
  symmetric: false   # the runs measured as trained (true: over their 8 symmetries)
  baselines: []       # classifiers the sweep does not train, rows beside its runs: geometric,
                      # default (the shipped checkpoint) or a run folder: [geometric, default]
synthetic:            # what is generated when neither test nor real is given
  test_size: 400      # shapes of the recipe's test split
  scenes: 5           # shapes.scenes scenes (3 objects each)
  seed: 0
calibrate: true       # fit a temperature on the recipe's validation split, apply it everywhere
                      # (false: the one stored with the checkpoint, 1 where it has none)
calibration_size: 800
wrong_examples: 6     # misclassified objects drawn in the report

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
