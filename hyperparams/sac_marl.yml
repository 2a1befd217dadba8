# RL Zoo hyperparameters of the MARL baseline (Lee, Yang, Lim, ICLR 2020): stock SAC with sb3_sbd's MARLPolicy,
# one actor (3 x 64) per agent on the agent's own sub-observation, one centralised twin critic (2 x 128) on the joint
# observation and action, SAC's one entropy coefficient with target entropy -|A| of the joint action. The policy
# reads the agent layout from the env named in policy_kwargs. SAC settings and budgets as sac_rl.yml.
#
#   rl_zoo3 train --algo sac --env JacoPickPushPlace-v0 -conf hyperparams/sac_marl.yml

default: &defaults
  policy: sb3_sbd.joint_sbd.policies.MARLPolicy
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

JacoBarMoving-v0:
  <<: *defaults
  policy_kwargs: "dict(agents='JacoBarMoving-v0')"
  n_timesteps: !!float 3.2e6
  buffer_size: 100000

AntPush-v0:
  <<: *defaults
  policy_kwargs: "dict(agents='AntPush-v0')"
  n_timesteps: !!float 3e6
  buffer_size: 200000
