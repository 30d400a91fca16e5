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
# The heater agent (docs/baselines.md, "Why the heater agents fail: a diagnosis", benchmarks/diagnose_rl.py on
# tuning seeds 100 and 101): its env (baselines.zoo) decides every 5 s and is rewarded with the normalised
# absolute error; gamma 0.99 (a horizon of 100 decisions, 500 s, against the 30 s dead time); rollouts of
# 40 steps and minibatches of 400, so that an update still spans 200 s of every env in five minibatches;
# n_timesteps: 10 000 episodes of 200 decisions (snapshots at 600 and 3 000 too).
# The gains agents keep the recipe of the search (the anchor below).
ThermalFOPDTHeater-v0:
  n_envs: 50
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 40
  batch_size: 400
  n_epochs: 10
  learning_rate: !!float 1e-3
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0}
ThermalFOPDTGainsResidual-v0: &ppo
  n_envs: 50
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 200
  batch_size: 2000
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0}
ThermalFOPDTGainsWide-v0:
  <<: *ppo
  batch_size: 256
