# The first implementation's recipe of the Jaco primitives, now an option: hyperparams/sac_sbd.yml (the paper's
# Table 3) plus scripted demonstrations. It removes the diversity: the demonstrations do not depend on z and the
# anchoring pulls the actor back to them, so z stops mattering (docs/sac_sbd.md). On the first implementation's envs,
# 100k env steps of the paper's recipe alone had taught no pick and no push (docs/results.md).
# Here sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback seeds the replay buffer with 200 noisy episodes of the scripted
# controller (sb3_sbd/envs/jaco/scripted.py), clones them into the actor, fits the critics to the clone, and pulls the
# actor back towards the demonstrations before every rollout; the learning rate is 10x below the paper's because a
# cloned grasp breaks under a few hundred actor steps at 3e-4 (measured, docs/results.md).
#
# The first implementation's primitives were trained before SACSBD followed the reference's training: the
# settings below keep what they were trained with (raw inputs, the paper's networks, no target clamp, the bonus on
# s'). Demonstrations and input normalisation have not been measured together.
#
#   rl_zoo3 train --algo sac_sbd --env JacoPick-v0 -conf hyperparams/sac_sbd_demos.yml
#   CONF=hyperparams/sac_sbd_demos.yml bash examples/train_primitives.sh pick-right    # the same, by the recipe script
#   python examples/train_primitive.py --demonstrations sb3_sbd.envs.jaco.scripted.ScriptedPick   # from Python
demos: &demos
  n_timesteps: !!float 3e4
  policy: 'MlpPolicy'
  policy_kwargs: "dict(normalize_observations=False, net_arch=dict(pi=[64, 64, 64], qf=[128, 128]))"
  clamp_target_q: false
  bonus_on: next_state
  learning_rate: !!float 3e-5
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  buffer_size: 100000
  learning_starts: 0  # SB3 acts at random before learning_starts, which would bury the cloned policy's experience
  train_freq: [1, "episode"]
  gradient_steps: 50
  latent_dim: 5
  diversity_coef: 0.1
  monitor_kwargs: dict(info_keywords=('is_success',))  # rl_zoo3 plot_train -y success

JacoPick-v0:
  <<: *demos
  diversity_coef: 0.01
  callback:
    - sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback:
        controller: sb3_sbd.envs.jaco.scripted.ScriptedPick
        episodes: 200
        noise_std: 0.2
        bc_steps: 3000
        bc_anchor_steps: 50
        verbose: 1

JacoPush-v0:
  <<: *demos
  callback:
    - sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback:
        controller: sb3_sbd.envs.jaco.scripted.ScriptedPush
        episodes: 200
        noise_std: 0.2
        bc_steps: 3000
        bc_anchor_steps: 50
        verbose: 1

JacoPlaceCenter-v0:
  <<: *demos
  callback:
    - sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback:
        controller: sb3_sbd.envs.jaco.scripted.ScriptedPlace
        episodes: 200
        noise_std: 0.2
        bc_steps: 3000
        bc_anchor_steps: 50
        verbose: 1

JacoPlaceTowardsArm-v0:
  <<: *demos
  callback:
    - sb3_sbd.sac_sbd.demonstrations.DemonstrationCallback:
        controller: sb3_sbd.envs.jaco.scripted.ScriptedPlace
        episodes: 200
        noise_std: 0.2
        bc_steps: 3000
        bc_anchor_steps: 50
        verbose: 1
