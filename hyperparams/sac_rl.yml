# RL Zoo hyperparameters of the RL baseline (Lee, Yang, Lim, ICLR 2020): stock SAC on the composite task's full
# observation and action, with the paper's networks (actor 3 x 64, twin critics 2 x 128, ReLU) and SAC settings
# (Table 3: lr 3e-4, batch 256, gamma 0.99, tau 0.005, 50 gradient steps after each episode, 1000-episode buffer).
#
#   rl_zoo3 train --algo sac --env JacoPickPushPlace-v0 -conf hyperparams/sac_rl.yml
#   python -m sb3_sbd methods train rl JacoPickPushPlace-v0     (the same, with the runner's seeds and evaluations)
#
# Budget: the env steps of the modular methods including their primitives' training (docs/baselines.md), so that
# every method's learning curve spans the same env steps: 2M + 0.9M, 2M + 1.2M, 1M + 2M.

default: &defaults
  policy: 'MlpPolicy'
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64, 64], qf=[128, 128]))"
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
  buffer_size: 150000  # 1000 episodes of 150 steps

JacoBarMoving-v0:
  <<: *defaults
  n_timesteps: !!float 3.2e6
  buffer_size: 100000  # 1000 episodes of 100 steps

AntPush-v0:
  <<: *defaults
  n_timesteps: !!float 3e6
  buffer_size: 200000  # 1000 episodes of 200 steps
