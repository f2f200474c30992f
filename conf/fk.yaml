# stewart-fk input=<log .csv|.parquet> out=<.csv|.parquet> [solver=hybrid|learned|newton] [run=<model>]
# Typed by stewart.config.schemas.FKSpec.
defaults:
  - fk_schema
  - platform: paper   # newton's platform; learned and hybrid use the model's own
  - logger: mlflow
  - _self_
  - override hydra/job_logging: stdout  # logs to the terminal only

input: ???          # required: t and L1..L6, optionally dL1..dL6 and ddL1..ddL6
out: ???            # required
solver: hybrid      # hybrid (learned estimate, then NR), learned, or newton (NR from home, then each last pose)
run: null           # the trained model (run id, models:/<name>@<alias>, or .ckpt): learned and hybrid
nan: stop           # a row with a missing value: stop, or skip (left out, listed, flagged in the output)
rates: savgol       # a log without rates: causal savgol or backward differences
window: 15          # a network's leg rates: savgol's samples over the lengths
order: 2            # … and its polynomial degree
pose_window: 51     # solver=newton: the pose rates, savgol's samples over NR's poses (1 s at 50 Hz)
pose_order: 3       # … and its degree: the suite's classical bar, NR + a causal cubic on its poses

hydra:
  run:
    dir: .
  output_subdir: null
