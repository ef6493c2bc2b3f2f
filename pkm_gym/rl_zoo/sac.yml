# RL Baselines3 Zoo hyperparameters (rl_zoo3) for SAC on every pkm-gym env id:
#   python -m rl_zoo3.train --algo sac --env pkm_gym/Puma560EyeToHand-v0 \
#       --gym-packages pkm_gym --conf-file pkm_gym.rl_zoo.sac
# The [sac] table of controllers/learning/rl_hyperparams.toml (pkm-gym train's own), written the
# way the zoo reads it; tests/test_rl_zoo.py holds the two equal. Sources:
#   zoo-sac: RL Baselines3 Zoo, hyperparams/sac.yml, entry FetchReach-v1
#            (github.com/DLR-RM/rl-baselines3-zoo, commit 00128b5d46d4)
#   pkm-gym: the budget of the shipped SAC models (docs/training.md)
# Every id is goal-conditioned (a Dict observation with observation, achieved_goal and
# desired_goal, and a batched compute_reward), so hindsight replay applies to all.

pkm_gym/Puma560EyeToHand-v0: &sac
  n_timesteps: 100000                    # pkm-gym (zoo-sac: 20000)
  policy: MultiInputPolicy               # zoo-sac
  buffer_size: 1000000                   # zoo-sac
  ent_coef: auto                         # zoo-sac
  batch_size: 256                        # zoo-sac
  gamma: 0.95                            # zoo-sac
  learning_rate: 0.001                   # zoo-sac
  learning_starts: 1000                  # zoo-sac
  normalize: true                        # zoo-sac (VecNormalize's defaults: observations and rewards)
  replay_buffer_class: HerReplayBuffer   # zoo-sac
  replay_buffer_kwargs:                  # zoo-sac
    goal_selection_strategy: future
    n_sampled_goal: 4
    copy_info_dict: true                 # pkm-gym: relabelled rewards see info["failure"]
  policy_kwargs:                         # zoo-sac
    net_arch: [64, 64]
  # The env's info["is_success"] in the zoo's monitor.csv files.
  monitor_kwargs: dict(info_keywords=("is_success",))
pkm_gym/Puma560EyeInHand-v0: *sac
pkm_gym/Js10EyeToHand-v0: *sac
pkm_gym/Js10EyeInHand-v0: *sac
pkm_gym/Puma560TwoDof-v0: *sac
pkm_gym/Puma560FarLandmark-v0: *sac
pkm_gym/UR5eEyeToHand-v0: *sac
pkm_gym/UR5eEyeInHand-v0: *sac
pkm_gym/PandaEyeToHand-v0: *sac
pkm_gym/PandaEyeInHand-v0: *sac
