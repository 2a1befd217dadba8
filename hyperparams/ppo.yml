# RL Zoo hyperparameters of the meta policy of Modular-SBD (Lee, Yang, Lim, ICLR 2020): stock PPO with
# sb3_sbd's MetaPolicy (3 x 64 ReLU, categorical skill x Gaussian z per agent) on the hierarchical env of
# frozen primitives. Paper: lr 3e-4, clip 0.2, GAE 0.95, gamma 0.99, value coef 0.5; T_low 1 (Jaco), 5 (Ant).
# The Modular baseline (skills only, primitives without z) is in ppo_modular.yml.
#
#   rl_zoo3 train --algo ppo --env JacoPickPushPlace-v0 -conf hyperparams/ppo.yml
#
# n_timesteps counts PPO (meta) steps; Monitor sits under the hierarchical env, so monitor.csv episode lengths
# and the success curves of sb3_sbd.analysis.evaluation count env steps. Every task uses the primitives shipped with the
# package (names such as jaco2/pick-right or ant0/up, see sb3_sbd.shipped_primitives()); a path to a primitive's
# model zip works in their place.

default: &defaults
  policy: sb3_sbd.composition.meta_policy.MetaPolicy
  # The reference's schedule (rl/config.py, rl/trainer.py): a rollout of 1000 env steps, then 50 minibatches of 256
  # drawn with replacement. In SB3 terms (docs/composition.md, "The PPO schedule"): n_steps = 1000 / T_low meta
  # steps, minibatches of 250 (1000 / 4), 13 epochs: 52 minibatches, 13,000 samples against the reference's 12,800.
  n_steps: 1000
  batch_size: 250
  n_epochs: 13
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  vf_coef: 0.5
  ent_coef: !!float 1e-4
  max_grad_norm: 100  # the reference's value; its meta agent clips no gradient (SB3's default: 0.5)
  # the meta input normalised by running statistics, clipped to +-5 after normalisation (the reference's clip_range)
  normalize:
    norm_obs: true
    norm_reward: false
    clip_obs: 5.0
  monitor_kwargs: dict(info_keywords=('is_success',))
  # Model and normalisation statistics every 100k meta steps, so that a killed run resumes with
  # -i <run>/checkpoint_<n>_steps.zip (sb3_sbd/common/checkpoints.py)
  callback:
    - sb3_sbd.common.checkpoints.ResumableCheckpointCallback:
        save_freq: 100000

JacoPickPushPlace-v0:
  <<: *defaults
  n_timesteps: !!float 2e6  # 2M env steps (the reference's budget)
  env_wrapper:
    - sb3_sbd.composition.HierarchicalSkillEnv:
        primitives:
          right:
            - jaco2/pick-right
            - jaco2/place-center
          left:
            - jaco2/push-left
        skill_interval: 1
    - sb3_sbd.composition.FlatHybridAction

JacoBarMoving-v0:
  <<: *defaults
  n_timesteps: !!float 2e6  # 2M env steps; the left arm reuses the right-arm primitives, as the reference does
  env_wrapper:
    - sb3_sbd.composition.HierarchicalSkillEnv:
        primitives:
          right:
            - jaco2/pick-right
            - jaco2/place-towards-arm
          left:
            - jaco2/pick-right
            - jaco2/place-towards-arm
        skill_interval: 1
        allow_other_agents: true  # the right-arm primitives act for the left arm too
    - sb3_sbd.composition.FlatHybridAction

AntPush-v0:
  <<: *defaults
  # 1000 env steps = 200 meta steps at T_low = 5; 50 minibatches of 256 drawn from 200 transitions are 50 passes
  # over nearly the whole rollout: here 50 epochs of one minibatch of all 200
  n_steps: 200
  batch_size: 200
  n_epochs: 50
  n_timesteps: !!float 2e5  # 2e5 meta steps = 1M env steps at T_low = 5 (the reference's budget)
  # The reference's meta PPO (rl/meta_ppo_agent.py, rl/policies/ of clvrai/coordination; docs/composition.md,
  # "The reference's meta policy"): 2 x 64 actor and critic, a state-dependent log-std of z, the categorical entropies
  # scaled by 10 and the entropy term added to the loss (so minimised: SB3 subtracts ent_coef x entropy, hence the
  # minus), advantages normalised per episode (the callback below) rather than per minibatch. The Jaco entries keep
  # the settings their shipped meta policies were trained with.
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), state_dependent_log_std=True, categorical_entropy_scale=10.0)"
  ent_coef: !!float -1e-4
  normalize_advantage: false
  callback:
    - sb3_sbd.common.checkpoints.ResumableCheckpointCallback:  # every 20k meta steps = 100k env steps
        save_freq: 20000
    - sb3_sbd.composition.advantages.EpisodeAdvantageNormalization
  env_wrapper:
    - sb3_sbd.composition.HierarchicalSkillEnv:
        primitives:  # a set per ant, each direction its own run (the reference's ant-1 and ant-2 runs), 500k steps
          ant0:
            - ant0/up
            - ant0/down
            - ant0/left
            - ant0/right
          ant1:
            - ant1/up
            - ant1/down
            - ant1/left
            - ant1/right
        skill_interval: 5
        timeout_as_terminal: true  # the time limit is terminal at the meta level, as in the reference
        latent_bound: null  # z unbounded, as in the reference; each primitive's input normalisation clips it (+-200 raw, +-5 normalised)
    - sb3_sbd.composition.FlatHybridAction
