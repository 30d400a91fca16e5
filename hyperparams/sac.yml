# SAC (stable-baselines3) on the RL agents' envs of baselines.zoo, in RL Baselines3 Zoo's format:
#   python -m rl_zoo3.train --algo sac --env ThermalFOPDTHeater-v0 --gym-packages baselines.zoo \
#       --conf-file hyperparams/sac.yml
# (on SB3's DummyVecEnv of single envs; "python -m baselines.zoo_train" with the same arguments trains on the
# native vector env, keeping the normalize entry: docs/baselines.md, benchmarks/bench_zoo_train.py)
# Origin (docs/baselines.md, "Hyperparameter search"): SB3's SAC defaults (Haarnoja et al. 2018) except
# 50 envs with 2 gradient steps of 512 samples per 50 env steps (SB3's default of one step per env step
# runs about 250 steps/s here: 600 episodes would take 40 min per seed), 64-64 networks (4x faster than
# 256-256), gamma 0.995 as PPO, and the learning rate chosen per agent by the search on tuning seed 100
# (benchmarks/tune_rl.py stage 1: 1e-3 for the heater and wide gains agents, 3e-4 for the residual one).
# n_timesteps: 600 episodes, the optimisers' budget (3 000 would take 13-16 min per seed: docs/baselines.md).
# The heater agent: the heater env of the PPO heater agent (5 s decisions, the normalised absolute error as
# its reward; baselines.zoo) and its gamma 0.99; learning starts after the same 10 episodes (2 000 steps) and
# takes the same gradient steps per episode (10 per 50 env steps); n_timesteps: 600 episodes of 200 decisions.
# The gains agents keep the recipe of the search (the anchor below).
ThermalFOPDTHeater-v0:
  n_envs: 50
  n_timesteps: !!float 1.2e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  learning_rate: !!float 1e-3
  buffer_size: 600000
  learning_starts: 2000
  batch_size: 512
  train_freq: 1
  gradient_steps: 10
  gamma: 0.99
  tau: 0.005
  policy_kwargs: {net_arch: [64, 64]}
ThermalFOPDTGainsWide-v0: &sac
  n_envs: 50
  n_timesteps: !!float 6e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  learning_rate: !!float 1e-3
  buffer_size: 600000
  learning_starts: 10000
  batch_size: 512
  train_freq: 1
  gradient_steps: 2
  gamma: 0.995
  tau: 0.005
  policy_kwargs: {net_arch: [64, 64]}
ThermalFOPDTGainsResidual-v0:
  <<: *sac
  learning_rate: !!float 3e-4
