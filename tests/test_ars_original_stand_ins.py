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


LIKE_ARS_FILTER = """
import numpy as np

class RunningStat(object):
    def __init__(self, shape=None):
        self._n = 0
        self._M = np.zeros(shape)

    def push(self, x):
        self._n += 1
        self._M[...] += (np.asarray(x) - self._M) / self._n

    @property
    def mean(self):
        return self._M

class MeanStdFilter(object):
    def __init__(self, shape):
        self.rs = RunningStat(shape)
        self.mean = np.zeros(shape)

    def __call__(self, x):
        self.rs.push(x)
        return np.asarray(x) - self.mean

    def stats_increment(self):
        self.mean = self.rs.mean
"""


@pytest.mark.parametrize("frozen", [False, True])
def test_the_frozen_mean_copies_the_filters_mean_at_each_update(ars_original, monkeypatch, frozen):
    module, code = ars_original
    (code / "ars.py").write_text("import filter\n\nclass LinearPolicy(object):\n    pass\n")
    (code / "filter.py").write_text(textwrap.dedent(LIKE_ARS_FILTER))
    monkeypatch.setattr(sys, "path", list(sys.path))
    replaced = ("gym", "ray", "parser", "ars", "filter")  # load_ars puts its stand-ins in sys.modules
    before = {name: sys.modules.pop(name) for name in replaced if name in sys.modules}
    try:
        module.load_ars(code, frozen_mean=frozen)
        normalise = sys.modules["filter"].MeanStdFilter((2,))
    finally:
        for name in replaced:
            sys.modules.pop(name, None)
        sys.modules.update(before)
    normalise(np.array([2.0, 4.0]))
    normalise.stats_increment()
    normalise(np.array([4.0, 8.0]))  # as ars.py's rollouts push the states they act on
    # as ars.py is, the mean it normalises by is the running mean's own array and moves with it
    expected = [3.0, 6.0] if not frozen else [2.0, 4.0]
    np.testing.assert_array_equal(normalise.mean, expected)
