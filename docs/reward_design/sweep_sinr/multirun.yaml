hydra:
  run:
    dir: outputs/plan/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/sweep_sinr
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
  mode: MULTIRUN
  searchpath: []
  callbacks:
    sweep_summary:
      _target_: uav_marl.analysis.sweep_summary.SweepSummary
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.sweep.dir=runs/sweep_sinr
    - hydra.mode=MULTIRUN
    task:
    - preset=mission_sinr
    - episodes=8
    - planner.iterations=60
    - env.w_visit=0,3000,30000
    - env.w_delivery=0,10
    - experiment.torch_threads=1
    - figures=false
  job:
    name: plan
    chdir: false
    override_dirname: env.w_delivery=0,10,env.w_visit=0,3000,30000,episodes=8,experiment.torch_threads=1,planner.iterations=60,preset=mission_sinr
    id: ???
    num: ???
    config_name: plan
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - figures
        - gif
        - device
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
    output_dir: ???
    choices:
      planner: cem
      env: paper
      env/link: unit_disc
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
checkpoint: null
policy: planner
env:
  n_uavs: 6
  n_landmarks: 2
  l_wave: 5.0
  link:
    name: unit_disc
    tx_power_dbm: 20.0
    frequency_hz: 2400000000.0
    bandwidth_hz: 20000000.0
    noise_figure_db: 7.0
    path_loss_exponent: 2.5
    metres_per_unit: 100.0
    reference_distance_m: 1.0
  limit: 13.0
  accel: 0.5
  velocity_decay: 0.75
  dt: 0.1
  max_steps: 100
  bs_radius: 0.5
  visit_radius: 0.5
  w_landmark: 1.0
  w_separation: 1.0
  w_connectivity: null
  w_base: null
  w_capacity: 0.0
  capacity_rate: 100000000.0
  w_visit: 0.0
  w_delivery: 0.0
  delivery_rate: 0.0
  shared_reward: false
  agent_id: true
  normalize_observations: false
  check_actions: true
preset: mission_sinr
planner:
  population: 256
  elites: 25
  iterations: 60
  smoothing: 0.5
  init: relay
  init_confidence: 0.5
  elite_memory: false
  patience: 0
  simplify_rounds: 0
  simplify_window: 10
  seed: 0
yardstick: false
sampled: false
episodes: 8
seed: 12345
device: auto
figures: false
gif: false
overrides: {}
write_to_run: false
experiment:
  torch_threads: 1
