"""The stand-ins with which ``benchmarks/ars_original.py`` runs ARS's own ``ars.py``: a code folder
written here calls them as ``ars.py`` does (``gym.make``, ``env.seed``, ``reset``, ``step``,
``spec.timestep_limit``; a Ray actor, a remote function, ``ray.get`` and ``ray.put``)."""

import importlib.util
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

ROOT = Path(__file__).parents[1]
LIKE_ARS = """
import parser
import gym
import ray
import numpy as np

@ray.remote
class Worker(object):
    def __init__(self, seed, env_name):
        self.env = gym.make(env_name)
        self.env.seed(seed)

    def rollout(self, weights):
        total, steps, ob = 0.0, 0, self.env.reset()
        for _ in range(self.env.spec.timestep_limit):
            ob, reward, done, _ = self.env.step(np.dot(weights, ob))
            total, steps = total + reward, steps + 1
            if done:
                break
        return total, steps

@ray.remote
def noise():
    return np.arange(4.0)

def returns(seed, weights):
    worker = Worker.remote(seed, env_name="Swimmer-v5")
    ids = [worker.rollout.remote(ray.put(weights)) for _ in range(2)]
    return ray.get(ids), ray.get(noise.remote())
"""


@pytest.fixture
def ars_original(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("ars_original", ROOT / "benchmarks" / "ars_original.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    (tmp_path / "ars.py").write_text(textwrap.dedent(LIKE_ARS))
    monkeypatch.delitem(sys.modules, "ars", raising=False)
    return module, tmp_path


def test_a_seeded_worker_runs_the_environments_episodes_through_the_old_api(ars_original):
    module, _ = ars_original
    env = module.OldGymEnv("Swimmer-v5")
    env.seed(3)
    first = env.reset()
    env.seed(3)
    np.testing.assert_array_equal(env.reset(), first)  # seeded once, the same start again
    assert not np.array_equal(env.reset(), first)  # later resets continue the stream
    observation, reward, done, _ = env.step(np.zeros(2))
    assert observation.shape == (8,) and isinstance(reward, float) and done is False
    assert env.spec.timestep_limit == 1000


def test_the_local_ray_calls_actors_and_functions_in_this_process(ars_original, monkeypatch):
    module, code = ars_original
    for name, stand_in in module._stand_ins().items():
        monkeypatch.setitem(sys.modules, name, stand_in)
    monkeypatch.syspath_prepend(str(code))
    ars = importlib.import_module("ars")
    (first, second), noise = ars.returns(0, np.zeros((2, 8)))
    assert first[1] == second[1] == 1000  # Swimmer's episodes run to the limit
    assert first[0] != second[0]  # two starts of one seeded stream
    np.testing.assert_array_equal(noise, np.arange(4.0))


def test_a_folder_without_ars_py_is_refused(ars_original, tmp_path):
    module, _ = ars_original
    with pytest.raises(SystemExit, match=r"no ars\.py in"):
        module.load_ars(tmp_path / "elsewhere")
