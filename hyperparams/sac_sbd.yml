# RL Zoo hyperparameters of SAC-SBD primitives, the reference's recipe (paper Table 3, clvrai/coordination
# rl/config.py and README): lr 3e-4, batch 256, gamma 0.99, tau 0.005 (polyak 0.995), a replay buffer of 1000
# episodes, 50 gradient steps after each episode, the policy acting from the first step (no random warm-up), target Q
# clamped to +-1/(1-gamma) = +-100, the bonus on the state the action was taken in, inputs normalised inside the
# policy (SACSBD's defaults), actor 2 x 64 and critics 2 x 64 (the reference code's networks, SACSBDPolicy's default);
# diversity 0.01 for pick, 0.1 elsewhere; discriminator loss weight 10 for the Jaco pick, place-to-center and push
# primitives, 1 elsewhere; the time limit a terminal state and the output layers of actor and discriminator
# initialised in +-1e-3 (SACSBD's timeout_as_terminal and near_zero_output_init defaults, as the reference). The
# default config of `rl_zoo3 train --algo sac_sbd` (see sb3_sbd/experiments/zoo.py).
default: &defaults
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  learning_rate: !!float 3e-4
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  buffer_size: 100000  # 1000 episodes of 100 steps
  learning_starts: 0
  train_freq: [1, "episode"]
  gradient_steps: 50
  latent_dim: 5
  diversity_coef: 0.1
  bonus_on: state
  clamp_target_q: true
  discriminator_loss_weight: 1.0
  # Model and replay buffer every 10k steps, so that a killed run resumes with -i <run>/checkpoint_<n>_steps.zip
  # losing at most 10k steps (sb3_sbd/common/checkpoints.py). A yml that sets its own `callback:` list replaces this one.
  # Every 50k steps, the held-out diversity of the current actor and discriminator on fresh deterministic episodes
  # (diversity/readout_nats, diversity/discriminator_bonus, diversity/z_share_*; sb3_sbd/analysis/diversity.py).
  callback:
    - sb3_sbd.common.checkpoints.ResumableCheckpointCallback:
        save_freq: 10000
    - sb3_sbd.analysis.diversity.HeldOutDiversityCallback:
        eval_freq: 50000

# sb3-sbd's envs record is_success in the Monitor (rl_zoo3 plot_train -y success); `default`, for other envs, does not.
# The reference's right-arm pick pays no stability terms: its loop updates the previous block pose before it measures
# the right arm's move, so both terms are always 0 there (docs/envs_jaco.md). From scratch, with them the arm learns
# to reach and never lifts in 300k steps; without them it picks (docs/results.md).
JacoPick-v0:
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults
  diversity_coef: 0.01
  discriminator_loss_weight: 10.0
  env_kwargs:
    stability_xy_coef: 0.0
    stability_rotation_coef: 0.0

JacoPlaceCenter-v0:
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults
  discriminator_loss_weight: 10.0

JacoPlaceTowardsArm-v0:
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults

JacoPush-v0:
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults
  discriminator_loss_weight: 10.0

JacoPickPushPlace-v0:
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults
  n_timesteps: !!float 2e6
  buffer_size: 150000  # 1000 episodes of 150 steps

JacoBarMoving-v0:
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults
  n_timesteps: !!float 2e6

AntMove-v0: &ant
  monitor_kwargs: dict(info_keywords=('is_success',))
  <<: *defaults
  n_timesteps: !!float 5e5
  buffer_size: 200000  # 1000 episodes of 200 steps

AntMoveUp-v0:
  <<: *ant

AntMoveDown-v0:
  <<: *ant

AntMoveLeft-v0:
  <<: *ant

AntMoveRight-v0:
  <<: *ant

AntPush-v0:
  <<: *ant
  n_timesteps: !!float 1e6
