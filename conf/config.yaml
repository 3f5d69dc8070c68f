# Training config: `uav-marl-train` (or `python -m uav_marl.cli.train`).
# Groups mirror the package: env -> UavSwarmEnv, algo -> the algorithm's loss, policy and
# optimiser (uav_marl.algorithms: mat, mappo, ippo), model -> the networks it builds (picked
# by the algo's YAML), collector -> rollout size, logger, experiment, warm_start -> a scripted
# teacher before PPO (uav_marl.training.teaching), curriculum -> the landmark range over the run.
defaults:
  - base_config
  - env: paper
  - algo: mat
  - collector: default
  - logger: csv
  - planner: cem  # the planner's keys: warm_start=planner plans with them
  - warm_start: none  # warm_start=relay|planner: clone a teacher first (a taught run)
  - curriculum: none  # curriculum=linear|coverage: landmarks near the BS first
  - experiment: quick
  - search: null  # search=reward_weights: the Optuna reward-weight search
  - _self_

# torch.compile the env step and MAT's teacher-forced pass. Meant for GPUs: on a CPU,
# inductor's kernels hold the GIL, so the gradient workers take turns on them
# (benchmarks/README.md).
compile: false

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${experiment.name}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${experiment.name}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:  # job folder names: what the job learns, not speed or output keys
        # The one list of the keys that do not change what a job learns: Hydra leaves them
        # out of job folder names, resume=auto matches runs without them, and the sweep
        # summary and the report group jobs without them (uav_marl/analysis/sweep_summary.py).
        exclude_keys:
          - experiment.progress
          - experiment.gif
          - experiment.figures
          - experiment.torch_threads
          - experiment.device
          - algo.gradient_workers
          - algo.chunk_frames
          - logger.backend
          - logger.project
          - logger.wandb_mode
          - experiment.objective  # its values hold a '/'
          - resume  # resume=auto finds a run by the other overrides
  callbacks:  # <sweep dir>/sweep_summary.md when a multirun ends (uav_marl/analysis/sweep_summary.py)
    sweep_summary:
      _target_: uav_marl.analysis.sweep_summary.SweepSummary
  job_logging:  # per-iteration lines go to <run_dir>/train.log; the console has the tqdm bar
    handlers:
      console:
        level: WARNING
