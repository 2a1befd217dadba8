# RL Zoo hyperparameters of the MARL-SBD baseline (Lee, Yang, Lim, ICLR 2020): sb3_sbd's JointSBD with the
# MARLSBDPolicy: the PPO meta policy outputs one behavior embedding per agent (latent_dim = 2 agents x N_z 5) every
# T_low env steps; agent i's SAC actor reads its own sub-observation and z_i, the centralised twin critic reads the
# joint observation, all z and the joint action, and one discriminator per agent recovers z_i from the agent's own
# sub-observation. Schedule, meta policy and budgets as joint_sbd.yml.
#
#   rl_zoo3 train --algo joint_sbd --env JacoPickPushPlace-v0 -conf hyperparams/joint_sbd_marl.yml

default: &defaults
  policy: MARLSBDPolicy
  latent_dim: 10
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
  policy_kwargs: "dict(agents='JacoPickPushPlace-v0')"
  n_timesteps: !!float 2.9e6
  buffer_size: 150000
  skill_interval: 1
  meta_kwargs: &meta
    n_steps: 150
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
  policy_kwargs: "dict(agents='JacoBarMoving-v0')"
  n_timesteps: !!float 3.2e6
  buffer_size: 100000
  skill_interval: 1
  meta_kwargs:
    <<: *meta
    n_steps: 100

AntPush-v0:
  <<: *defaults
  policy_kwargs: "dict(agents='AntPush-v0')"
  n_timesteps: !!float 3e6
  buffer_size: 200000
  skill_interval: 5
  meta_kwargs:
    <<: *meta
    n_steps: 40
    batch_size: 40
