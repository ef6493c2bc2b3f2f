# RL Baselines3 Zoo hyperparameters (rl_zoo3) for PPO on every pkm-gym env id:
#   python -m rl_zoo3.train --algo ppo --env pkm_gym/Puma560EyeToHand-v0 \
#       --gym-packages pkm_gym --conf-file pkm_gym.rl_zoo.ppo
# The [ppo] table of controllers/learning/rl_hyperparams.toml (pkm-gym train's own), written the
# way the zoo reads it; tests/test_rl_zoo.py holds the two equal. Sources:
#   zoo-ppo: RL Baselines3 Zoo, hyperparams/ppo.yml, entry Reacher-v2
#            (github.com/DLR-RM/rl-baselines3-zoo, commit 208b6fdf3a9a)
#   pkm-gym: docs/learned.md, "PPO at 2M env steps" (32 arms, batch 512)
#   sb3:     stable-baselines3 defaults (ActorCriticPolicy net_arch)
# PPO learns from the Dict observation as it is (no goal relabelling).

pkm_gym/Puma560EyeToHand-v0: &ppo
  n_timesteps: 2000000                   # pkm-gym (zoo-ppo: 1000000)
  n_envs: 32                             # pkm-gym (zoo-ppo: 1); 32 gym.make envs here
  policy: MultiInputPolicy               # zoo-ppo uses MlpPolicy; the Dict observation needs this
  n_steps: 512                           # zoo-ppo
  batch_size: 512                        # pkm-gym (zoo-ppo: 32)
  gamma: 0.9                             # zoo-ppo
  learning_rate: 0.000104019             # zoo-ppo
  ent_coef: 7.52585e-08                  # zoo-ppo
  clip_range: 0.3                        # zoo-ppo
  n_epochs: 5                            # zoo-ppo
  gae_lambda: 1.0                        # zoo-ppo
  max_grad_norm: 0.9                     # zoo-ppo
  vf_coef: 0.950368                      # zoo-ppo
  normalize: true                        # zoo-ppo (VecNormalize's defaults: observations and rewards)
  policy_kwargs:                         # sb3 default (zoo-ppo sets none)
    net_arch:
      pi: [64, 64]
      vf: [64, 64]
  # The env's info["is_success"] in the zoo's monitor.csv files.
  monitor_kwargs: dict(info_keywords=("is_success",))
pkm_gym/Puma560EyeInHand-v0: *ppo
pkm_gym/Js10EyeToHand-v0: *ppo
pkm_gym/Js10EyeInHand-v0: *ppo
pkm_gym/Puma560TwoDof-v0: *ppo
pkm_gym/Puma560FarLandmark-v0: *ppo
pkm_gym/UR5eEyeToHand-v0: *ppo
pkm_gym/UR5eEyeInHand-v0: *ppo
pkm_gym/PandaEyeToHand-v0: *ppo
pkm_gym/PandaEyeInHand-v0: *ppo
