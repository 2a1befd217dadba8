"""What SB3's callbacks and logger see of a SACSBD run: the env as given (as an eval env is), runs named after it."""

from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.env_util import make_vec_env

from sb3_sbd import SACSBD

TINY = dict(learning_starts=50, batch_size=32, buffer_size=2000, seed=0)


def test_get_env_is_the_env_as_given_so_eval_envs_match(recwarn):
    env = make_vec_env("Pendulum-v1", n_envs=1, seed=0)
    for coef, mode in ((0.1, "collection"), (0.1, "relabel"), (0.0, "collection")):
        model = SACSBD("MlpPolicy", env, diversity_coef=coef, bonus_mode=mode, **TINY)
        assert model.get_env() is env and model.env is not env  # z and the bonus are SACSBD's own wrappers
        model.learn(20, callback=EvalCallback(make_vec_env("Pendulum-v1", n_envs=1), eval_freq=10, n_eval_episodes=1))
    assert not [w for w in recwarn if "not of the same type" in str(w.message)]


def test_tensorboard_runs_are_named_after_the_algorithm(monkeypatch):
    from stable_baselines3.common import utils

    names = []
    original = utils.configure_logger
    monkeypatch.setattr(utils, "configure_logger", lambda *args, **kwargs: names.append(args[2]) or original(*args, **kwargs))
    SACSBD("MlpPolicy", "Pendulum-v1", **TINY).learn(1)
    SACSBD("MlpPolicy", "Pendulum-v1", **TINY).learn(1, tb_log_name="mine")
    assert names == ["SACSBD", "mine"]
