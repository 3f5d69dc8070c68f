hydra:
  run:
    dir: runs/quick3d_linked_mat_taught_decay_s1_360
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}_${experiment.name}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
        level: WARNING
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath: []
  callbacks:
    sweep_summary:
      _target_: uav_marl.analysis.sweep_summary.SweepSummary
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.run.dir=runs/quick3d_linked_mat_taught_decay_s1_360
    - hydra.mode=RUN
    task:
    - experiment=quick3d_linked
    - warm_start=relay_short
    - algo.teacher_coeff=0.3
    - algo.teacher_decay=0.995
    - experiment.seed=1
    - experiment.torch_threads=1
    - experiment.eval_episodes=64
    - warm_start.eval_episodes=64
    - experiment.iterations=360
    - resume=runs/quick3d_linked_mat_taught_decay_s1_360
  job:
    name: train
    chdir: false
    override_dirname: algo.teacher_coeff=0.3,algo.teacher_decay=0.995,experiment.eval_episodes=64,experiment.iterations=360,experiment.seed=1,experiment=quick3d_linked,warm_start.eval_episodes=64,warm_start=relay_short
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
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
        - experiment.objective
        - resume
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /work/main/runs/quick3d_linked_mat_taught_decay_s1_360
    choices:
      search: null
      experiment: quick3d_linked
      curriculum: none
      warm_start: relay_short
      planner: cem
      logger: csv
      collector: default
      algo: mat
      model: mat
      env: mpe
      env/link: a2g
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
