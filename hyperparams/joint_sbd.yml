# RL Zoo hyperparameters of the RL-SBD baseline (Lee, Yang, Lim, ICLR 2020): sb3_sbd's JointSBD, a PPO meta policy
# (3 x 64 ReLU, Gaussian z) that outputs one behavior embedding (N_z = 5) for the whole system every T_low env steps,
# and one latent-conditioned SAC policy (actor 3 x 64, critics 2 x 128) on the full observation and z, with its
# discriminator and diversity bonus (lambda_2 = 0.1). Both levels train after every episode: SAC 50 gradient steps
# (train_freq one episode), PPO once its rollout of one episode's meta steps is full (meta_kwargs n_steps).
# MARL-SBD is in joint_sbd_marl.yml.
#
#   rl_zoo3 train --algo joint_sbd --env JacoPickPushPlace-v0 -conf hyperparams/joint_sbd.yml
#
# n_timesteps counts env steps (SAC's); budgets as sac_rl.yml.

default: &defaults
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64, 64], qf=[128, 128]))"  # the paper's, as the other baselines
  latent_dim: 5
  diversity_coef: 0.1
  learning_rate: !!float 3e-4
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_starts: 1000
  train_freq: [1, "episode"]
  gradient_steps: 50
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  # model and replay buffer every 100k env steps, so that `methods train --resume` continues a stopped run
  # (sb3_sbd/common/checkpoints.py; the two newest buffers are kept, each the size of the replay memory)
  callback:
    - sb3_sbd.common.checkpoints.ResumableCheckpointCallback:
        save_freq: 100000

JacoPickPushPlace-v0:
  <<: *defaults
  n_timesteps: !!float 2.9e6
  buffer_size: 150000
  skill_interval: 1
  meta_kwargs: &meta
    n_steps: 150  # one episode of meta steps: PPO trains after every episode
    batch_size: 50
    n_epochs: 10
    learning_rate: !!float 3e-4
    gamma: 0.99
    gae_lambda: 0.95
    clip_range: 0.2
    vf_coef: 0.5
    ent_coef: 0.0

JacoBarMoving-v0:
  <<: *defaults
  n_timesteps: !!float 3.2e6
  buffer_size: 100000
  skill_interval: 1
  meta_kwargs:
    <<: *meta
    n_steps: 100

AntPush-v0:
  <<: *defaults
  n_timesteps: !!float 3e6
  buffer_size: 200000
  skill_interval: 5
  meta_kwargs:
    <<: *meta
    n_steps: 40  # 200 env steps / T_low 5
    batch_size: 40
