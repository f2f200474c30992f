# stewart-fk input=<log .csv|.parquet> out=<.csv|.parquet> [resolution_um=<µm>] [run=<model>] [solver=…]
# Typed by stewart.config.schemas.FKSpec.
defaults:
  - fk_schema
  - platform: paper   # newton's platform; learned and hybrid use the model's own
  - logger: mlflow
  - _self_
  - override hydra/job_logging: stdout  # logs to the terminal only

input: ???          # required: t and L1..L6, optionally dL1..dL6 and ddL1..ddL6
out: ???            # required
solver: auto        # auto: hybrid with a network's run=, NR without; hybrid (learned estimate, then NR), learned,
                    # or newton (NR from home, then each last pose)
run: null           # a trained network (run id, models:/<name>@<alias>, or .ckpt), or a filter run or .npz
nan: stop           # a row with a missing value: stop, or skip (left out, listed, flagged in the output)
rates: savgol       # a log without rates: causal savgol or backward differences
window: 15          # a network's leg rates: savgol's samples over the lengths
order: 2            # … and its polynomial degree
pose_rates: estimator  # NR's pose rates from a log without rates: the shipped rate estimator for resolution_um
                       # (stewart/deploy/estimators/), or savgol over NR's poses
resolution_um: null # µm a count of your encoder, which picks the shipped estimator (1, 10 and 100 are shipped);
                    # null: read from the log's lengths (a stated one the log contradicts is an error)
pose_window: 51     # savgol's samples over NR's poses (1 s at 50 Hz), and the estimator's fallback
pose_order: 3       # … and its degree: the suite's classical bar, NR + a causal cubic on its poses
plot: null          # a .png to draw the rates into, beside causal SG's, the warm-up shaded; null: no plot

hydra:
  run:
    dir: .
  output_subdir: null
