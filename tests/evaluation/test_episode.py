import json

import numpy as np
import pytest

from qexplore.envs.config import CorridorConfig
from qexplore.evaluation import Episode
from qexplore.evaluation.rollout import rollout

PATH = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.1], [0.6, 0.8, 0.2]], dtype=np.float32)


def test_an_episode_round_trips_through_json_with_and_without_its_path():
    episode = Episode(-48.0, 2, 2, "circular", -48.5, True, PATH)
    with_path = json.loads(json.dumps(episode.to_json()))
    assert list(with_path) == ["score", "steps", "cause", "world", "reward_sum", "noisy", "path"]
    assert Episode.from_json(with_path) == episode
    without = json.loads(json.dumps(episode.to_json(path=False)))
    assert "path" not in without and without["distance_m"] == pytest.approx(1.0)
    restored = Episode.from_json(without)
    assert restored == episode and restored.path is None


def test_how_an_episode_ended_has_one_name_and_its_words():
    assert (Episode(5.0, 5, 0).end, Episode(5.0, 5, 0).collided) == ("step cap", False)
    assert [Episode(-46.0, 4, cause).end for cause in (1, 2, 3)] == ["depth", "contact", "stuck"]
    assert Episode(-46.0, 4, 3).collided


def test_distance_and_coverage_are_measured_from_the_path():
    episode = Episode(2.0, 2, 0, path=PATH)
    assert episode.distance_m == pytest.approx(1.0)
    assert episode.coverage_m2 == 2 * 0.25  # cells (0, 0) and (1, 1)


@pytest.mark.parametrize(
    "row, named",
    [
        ({"steps": 3, "cause": 0}, "missing keys ['score']"),
        ({"score": 1, "steps": 1, "cause": 0, "total": 1}, "unknown keys ['total']"),
    ],
)
def test_a_row_that_is_no_episode_is_refused_naming_the_key(row, named):
    with pytest.raises(ValueError, match=named.replace("[", r"\[").replace("]", r"\]")):
        Episode.from_json(row)


def test_rollout_keeps_its_episodes_as_the_same_record_with_the_papers_score():
    config = CorridorConfig(width=32, height=24, max_episode_steps=20)
    (episode,) = rollout(["straight"], "straight", config, seed=0, episodes=1)
    assert isinstance(episode, Episode) and episode.world == "straight"
    assert episode.path.shape == (episode.steps + 1, 3)
    expected = episode.steps if not episode.collided else episode.steps - 1 - 50
    assert episode.score == expected and episode.reward_sum == expected
