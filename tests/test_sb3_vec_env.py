"""imitation_env.sb3: the acting seats of the vector game as an SB3 VecEnv."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecCheckNan

from imitation_env import imitation_game_v0
from imitation_env.sb3 import ActingSeatsVecEnv

SMALL = {"num_agents": 2, "num_samples": 10, "num_games": 2}


def judge_yes(n: int) -> np.ndarray:
    """Every acting seat's action: the origin, verdict component +1 ("same")."""
    actions = np.zeros((n, 7), dtype=np.float32)
    actions[:, 6] = 1.0
    return actions


def test_spaces_and_first_observations_are_the_acting_seats() -> None:
    venv = ActingSeatsVecEnv(num_envs=3, **SMALL)
    game = imitation_game_v0.vector_env(3, **SMALL)
    venv.seed(7)
    obs = venv.reset()
    expected = game.acting(game.reset(seed=7)[0])
    assert venv.observation_space.shape == game.single_observation_space.shape
    assert venv.action_space.shape == (7,)
    assert obs.shape == (3, game.single_observation_space.shape[0])
    assert obs.dtype == np.float32
    np.testing.assert_array_equal(obs, expected)


def test_the_verdict_is_credited_to_the_initiators_judge_transition() -> None:
    # Hand-computed: reward="verdict", feedback, every judge says "same": each game's turns are
    # DEMONSTRATE (initiator), IMITATE (imitator), JUDGE (initiator: reward 1), FEEDBACK
    # (imitator); 2 games, then the episode ends (truncated) at step 8 and restarts.
    venv = ActingSeatsVecEnv(num_envs=2, reward="verdict", feedback=True, **SMALL)
    venv.seed(0)
    venv.reset()
    rewards, dones, seats = [], [], []
    for _ in range(8):
        _, reward, done, infos = venv.step(judge_yes(2))
        rewards.append(reward.tolist())
        dones.append(done.tolist())
        seats.append([info["seat"] for info in infos])
    assert rewards == [[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0]] * 2
    assert dones == [[False, False]] * 7 + [[True, True]]
    for i in range(2):
        initiator, imitator = seats[0][i], seats[1][i]
        assert initiator != imitator
        assert [s[i] for s in seats[:4]] == [initiator, imitator, initiator, imitator]


@pytest.mark.parametrize(
    "setting", [{"reward": "similarity"}, {"reward": "discrimination", "similarity": 1.0}]
)
def test_rewards_are_the_acting_seats_and_every_player_gets_the_same(setting) -> None:
    kwargs = {**SMALL, "num_agents": 3, "num_games": 3, **setting}
    venv = ActingSeatsVecEnv(num_envs=4, **kwargs)
    game = imitation_game_v0.vector_env(4, **kwargs)
    venv.seed(3)
    venv.reset()
    game.reset(seed=3)
    rng = np.random.default_rng(0)
    keys = set()
    for _ in range(20):
        actions = rng.uniform(-1, 1, (4, 7)).astype(np.float32)
        seats = game.acting_agent
        _, reward, done, infos = venv.step(actions)
        keys.update(*infos)
        _, expected, _, truncated, _ = game.step(game.scatter(actions))
        np.testing.assert_array_equal(reward, expected[np.arange(4), seats].astype(np.float32))
        # the step's nonzero rewards go to the game's two players, equally: counted once here
        for i in range(4):
            paid = expected[i][expected[i] != 0]
            assert len(paid) in (0, 2)
            if len(paid):
                assert paid[0] == paid[1]
                assert np.float32(paid[0]) == reward[i]
        np.testing.assert_array_equal(done, truncated[:, 0])
    assert ("bits" in keys) == (setting["reward"] == "discrimination")


def test_episode_end_gives_the_terminal_observation_of_the_seat_that_acted() -> None:
    venv = ActingSeatsVecEnv(num_envs=2, **SMALL)
    game = imitation_game_v0.vector_env(2, **SMALL)
    venv.seed(1)
    venv.reset()
    game.reset(seed=1)
    for _ in range(8):
        seats = game.acting_agent
        obs, _, done, infos = venv.step(judge_yes(2))
        new, _, _, _, game_infos = game.step(game.scatter(judge_yes(2)))
    assert done.all()
    for i in range(2):
        assert infos[i]["TimeLimit.truncated"] is True
        np.testing.assert_array_equal(
            infos[i]["terminal_observation"], game_infos["final_obs"][i, seats[i]]
        )
        assert infos[i]["game"] == 1
        assert infos[i]["success"] is True
    np.testing.assert_array_equal(obs, game.acting(new))


def test_attributes_and_methods() -> None:
    venv = ActingSeatsVecEnv(num_envs=2, **SMALL)
    assert venv.render_mode is None
    assert venv.get_attr("num_agents") == [2, 2]
    assert venv.get_attr("num_agents", indices=1) == [2]
    assert venv.env_is_wrapped(object) == [False, False]
    venv.reset()
    assert [a.shape for a in venv.env_method("state", indices=[0])] == [
        (2, venv.env.state().shape[1])
    ]
    with pytest.raises(TypeError):
        ActingSeatsVecEnv(num_envs=2, env=venv.env)


def test_ppo_learns_on_it_without_nan() -> None:
    venv = VecCheckNan(ActingSeatsVecEnv(num_envs=4, **SMALL), raise_exception=True)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
