# Smoke profile: layered over params.yaml, shrinks every stage so the whole pipeline runs in a
# couple of minutes (tests, `dvc repro` checks). Use: bcnav stage run all --params params/smoke.yaml
generate:
  episodes_per_suite: 4
  workers: 1
ingest:
  demos_per_task: 1
  eval_demos_per_task: 1
  workers: 1
train:
  seeds: [0]
  workers: 1
  pretrain:
    epochs: 2
  finetune:
    epochs: 2
evaluate:
  trials_per_task: 1
  max_decisions: 20
  workers: 1
report:
  bootstrap_samples: 200
study:
  demo_counts: [1, 2]
