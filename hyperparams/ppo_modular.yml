# RL Zoo hyperparameters of the Modular baseline's meta policy: stock PPO with sb3_sbd's MetaPolicy picks one
# skill per agent (MultiDiscrete actions) every T_low env steps; the primitives were trained without z (latent_dim 0,
# diversity 0: the reference's Modular primitives). The Modular-SBD entries (skill and behavior embedding per agent)
# are in ppo.yml.
#
#   rl_zoo3 train --algo ppo --env JacoPickPushPlace-v0 -conf hyperparams/ppo_modular.yml
#
# n_timesteps counts PPO (meta) steps; Monitor sits under the hierarchical env, so monitor.csv episode lengths
# and the success curves of sb3_sbd.analysis.evaluation count env steps. Every task uses shipped primitives without z
# (names such as jaco2/pick-right-zfree or ant0/up-zfree, see sb3_sbd.shipped_primitives()); a path to a
# primitive's model zip works in their place.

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
            - jaco2/pick-right-zfree
            - jaco2/place-center-zfree
          left:
            - jaco2/push-left-zfree
        skill_interval: 1
        behavior: false

JacoBarMoving-v0:
  <<: *defaults
  n_timesteps: !!float 2e6  # 2M env steps; the left arm reuses the right-arm primitives, as the reference does
  env_wrapper:
    - sb3_sbd.composition.HierarchicalSkillEnv:
        primitives:
          right:
            - jaco2/pick-right-zfree
            - jaco2/place-towards-arm-zfree
          left:
            - jaco2/pick-right-zfree
            - jaco2/place-towards-arm-zfree
        skill_interval: 1
        allow_other_agents: true  # the right-arm primitives act for the left arm too
        behavior: false

AntPush-v0:
  <<: *defaults
  # 1000 env steps = 200 meta steps at T_low = 5; 50 minibatches of 256 drawn from 200 transitions are 50 passes
  # over nearly the whole rollout: here 50 epochs of one minibatch of all 200
  n_steps: 200
  batch_size: 200
  n_epochs: 50
  n_timesteps: !!float 2e5  # 2e5 meta steps = 1M env steps at T_low = 5 (the reference's budget)
  # The reference's meta PPO (rl/meta_ppo_agent.py, rl/policies/ of clvrai/coordination; docs/composition.md,
  # "The reference's meta policy"): 2 x 64 actor and critic, the categorical entropies
  # scaled by 10 and the entropy term added to the loss (so minimised: SB3 subtracts ent_coef x entropy, hence the
  # minus), advantages normalised per episode (the callback below) rather than per minibatch. The Jaco entries keep
  # the settings their shipped meta policies were trained with.
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), categorical_entropy_scale=10.0)"
  ent_coef: !!float -1e-4
  normalize_advantage: false
  callback:
    - sb3_sbd.common.checkpoints.ResumableCheckpointCallback:  # every 20k meta steps = 100k env steps
        save_freq: 20000
    - sb3_sbd.composition.advantages.EpisodeAdvantageNormalization
  env_wrapper:
    - sb3_sbd.composition.HierarchicalSkillEnv:
        primitives:  # the reference's Modular primitives: no z input (--diayn False), a set per ant, 500k steps
          ant0:
            - ant0/up-zfree
            - ant0/down-zfree
            - ant0/left-zfree
            - ant0/right-zfree
          ant1:
            - ant1/up-zfree
            - ant1/down-zfree
            - ant1/left-zfree
            - ant1/right-zfree
        skill_interval: 5
        timeout_as_terminal: true  # the time limit is terminal at the meta level, as in the reference
        behavior: false
