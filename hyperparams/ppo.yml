# PPO (stable-baselines3) on the RL agents' envs of baselines.zoo, in RL Baselines3 Zoo's format:
#   python -m rl_zoo3.train --algo ppo --env ThermalFOPDTHeater-v0 --gym-packages baselines.zoo \
#       --conf-file hyperparams/ppo.yml
# (on SB3's DummyVecEnv of single envs; "python -m baselines.zoo_train" with the same arguments trains on the
# native vector env, keeping the normalize entry: docs/baselines.md, benchmarks/bench_zoo_train.py)
# Origin (docs/baselines.md, "Hyperparameter search"): SB3's PPO defaults (Schulman et al. 2017) except
# the rollout and minibatch sizes, set for 50 envs of 1 000-step episodes (an update per 10 000 steps in
# minibatches of 2 000: 25 k env steps/s here instead of 6 k with minibatches of 64), gamma 0.995 (an
# episode is 1 000 decisions and the ITAE weight grows with time), and, per agent, the learning rate, the
# initial log-std of the actions and (wide gains agent) minibatches of 256, chosen by benchmarks/tune_rl.py
# on tuning seeds 100 and 101 (never the committed seeds 0-4): the best median nominal cost at 600
# episodes, a variant within 5 % of the best going to the cheaper one. n_timesteps: 3 000 episodes.
ThermalFOPDTHeater-v0: &ppo
  n_envs: 50
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 200
  batch_size: 2000
  n_epochs: 10
  learning_rate: !!float 1e-3
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0}
ThermalFOPDTGainsResidual-v0:
  <<: *ppo
  learning_rate: !!float 3e-4
ThermalFOPDTGainsWide-v0:
  <<: *ppo
  learning_rate: !!float 3e-4
  batch_size: 256
