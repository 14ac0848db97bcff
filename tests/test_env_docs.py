"""The environments' docs are the code's declarations (envs/docs.py, issue 25 item 5): the
Observation Space, Rewards and Info sections of SoftJet-v0's and SoftJet3D-v0's docstrings list
exactly what a live environment observes and reports, task by task."""

import gymnasium as gym
import numpy as np
import pytest

import softjet_env  # noqa: F401  (registers the environments)
from softjet_env.envs.docs import MARKERS
from softjet_env.envs.gym_env import SoftJetEnv
from softjet_env.envs.softjet3d import SoftJet3DEnv
from softjet_env.envs.tasks import tasks_for

ENVS = {"SoftJet-v0": (SoftJetEnv, "surge"), "SoftJet3D-v0": (SoftJet3DEnv, "6dof")}
CASES = [(env_id, task) for env_id, (_, kind) in ENVS.items() for task in tasks_for(kind)]


def _section(doc: str, title: str) -> str:
    start = doc.index(f"## {title}\n")
    end = doc.index("## ", start + 3)
    return doc[start:end]


def _rows(section: str) -> list[list[str]]:
    """The table rows of a docs section, cells stripped, without the header and rule."""
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in section.splitlines()
            if line.strip().startswith("|")]
    return rows[2:]


@pytest.mark.parametrize("env_id,task", CASES)
def test_the_docs_list_what_the_env_observes_and_reports(env_id, task):
    cls, _ = ENVS[env_id]
    doc = cls.__doc__
    assert not any(m in doc for m in MARKERS)  # every table was generated
    env = gym.make(env_id, task=task).unwrapped
    env.reset(seed=0)
    info = env.step(env.action_space.sample() * 0.0)[4]
    core = env.core
    # observations: the vehicle's rows 0..k-1, then this task's from k, in the env's order
    rows = _rows(_section(doc, "Observation Space"))
    k = len(core.vehicle.observation_entries)
    mine = [r for r in rows if int(r[0]) < k or r[1].startswith(f"``{task}``: ")]
    assert [(int(r[0]), r[2], r[3]) for r in mine] == [(i, e.scale, e.unit)
                                                      for i, e in enumerate(core.observation_entries)]
    assert [r[1].removeprefix(f"``{task}``: ") for r in mine] == [e.description for e in core.observation_entries]
    assert env.observation_space.shape == (len(mine),)
    # rewards: the task's terms are documented with it, and they are what the info reports
    rewards = _section(doc, "Rewards")
    bullet = rewards[rewards.index(f"* ``{task}``:"):]
    bullet = bullet[:bullet.index("\n    * ") if "\n    * " in bullet else len(bullet)]
    terms = core.task.reward_terms
    assert all(f"``{t}``" in bullet for t in terms)
    # info: the keys after a step are the documented ones (the vehicle's, the core's, this task's)
    documented = {r[0].strip("`") for r in _rows(_section(doc, "Info"))
                  if "only:" not in r[2] and not r[2].startswith("``") or r[2].startswith(f"``{task}``: ")}
    assert set(info) - set(terms) == documented


def test_a_step_s_reward_is_the_sum_of_its_documented_terms():
    env = gym.make("SoftJet3D-v0", task="waypoint").unwrapped
    env.reset(seed=1)
    for _ in range(5):
        _, r, _, _, info = env.step(np.array([0.5, 0.2, -0.3], dtype=np.float32))
        assert r == pytest.approx(sum(info[t] for t in env.core.task.reward_terms), rel=1e-12, abs=1e-12)
