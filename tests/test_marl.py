"""MARL baselines on the discrimination task: configuration, shaping, training, loading, playing."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

from baselines.agents.learners import make_learner
from baselines.agents.random_policy import RandomPolicy
from baselines.agents.rollout import rollout
from baselines.reproduction.population import measure
from baselines.rl.marl import MarlConfig, parallel_game


@pytest.mark.parametrize(
    "kwargs",
    [
        {"critic": "qmix"},
        {"library": "sb3", "critic": "mappo-obs"},
        {"library": "rllib"},
        {"library": "sb3", "critic": "mappo"},
        {"library": "sb3", "shared": False},
        {"num_agents": 1},
        {"execution_noise": -0.1},
        {"noise_mode": "loud"},
        {"frames": 0},
        {"similarity": -1.0},
        {"frames_per_batch": 1000, "minibatch": 300},
        {"acting_seats": True},
        {"acting_seats": True, "library": "sb3", "num_envs": 8},
        {"seats": "idle"},
        {"num_threads": 2},
        {"library": "sb3", "num_envs": 8, "num_threads": 9},
        {"library": "sb3", "num_envs": 8, "num_threads": 0},
        {"seats": "acting"},
        {"seats": "acting", "library": "sb3", "num_envs": 8},
        {
            "seats": "acting",
            "num_envs": 8,
            "frames_per_batch": 400,
            "minibatch": 200,
            "shared": False,
        },
        {
            "seats": "acting",
            "num_envs": 8,
            "frames_per_batch": 400,
            "minibatch": 200,
            "acting_seats": True,
        },
    ],
)
def test_config_rejects_what_it_cannot_train(kwargs):
    with pytest.raises(ValueError, match=r"\w"):
        MarlConfig(**kwargs)


def test_the_training_game_is_the_environments_task_through_flat_seats():
    config = MarlConfig(
        num_agents=3, intents=4, similarity=1.0, similarity_end=0.0, frames=40, num_samples=10,
        num_games=6, execution_noise=0.04, observation_noise=0.1, noise_mode="stereo",
    )  # fmt: skip
    env = parallel_game(config, copies=4)
    game = env.unwrapped.config
    assert (game.reward, game.intents, game.num_games) == ("discrimination", 4, 6)
    assert (game.execution_noise, game.observation_noise, game.noise_mode) == (0.04, 0.1, "stereo")
    assert (game.similarity, game.similarity_end) == (1.0, 0.0)
    assert game.similarity_horizon == 10  # each of the 4 copies makes 10 of the 40 steps
    assert env.observation_space("agent_0").shape == (14 + 3 * 10 + 4,)
    env.reset(seed=0)
    shaping = 0.0
    while env.agents:
        _, rewards, _, _, infos = env.step({a: np.zeros(7, np.float32) for a in env.agents})
        info = next((i for i in infos.values() if i), None)
        if info is not None:
            shaping += rewards[info["initiator"]]
    assert env.totals["games"] == 6  # the totals count the games, their unshaped bits
    assert shaping < 0.0
    with pytest.raises(ValueError, match="similarity_end"):
        MarlConfig(similarity_end=-1.0)


def test_mappo_critic_reads_the_environments_state_and_nothing_else():
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from baselines.rl.marl import build_modules, make_env, spec_sizes

    config = MarlConfig(critic="mappo", num_agents=3, num_samples=10, num_games=4)
    env, game = make_env(config, 0)
    observation_size, state_size = spec_sizes(env)
    assert state_size == game.unwrapped.state_space.shape[0] == 15 + 2 * 3 + 6 * 10
    actor, critic = build_modules(config, observation_size, state_size=state_size)
    assert critic.in_keys == ["state"]
    td = env.reset()
    for _ in range(3):  # into the game: the state holds the demonstration
        td = env.step(actor(td))["next"]
        np.testing.assert_array_equal(td["state"].numpy(), game.state())
    values = critic(td.clone())["agent", "state_value"]
    assert values.shape == (3, 1)
    blind = td.clone()
    blind["agent", "observation"] = torch.randn_like(blind["agent", "observation"])
    torch.testing.assert_close(critic(blind)["agent", "state_value"], values)
    moved = td.clone()
    moved["state"] = moved["state"] + 1.0
    assert not torch.allclose(critic(moved)["agent", "state_value"], values)
    with pytest.raises(ValueError, match="state"):
        build_modules(config, observation_size)
    _, by_observations = build_modules(MarlConfig(critic="mappo-obs"), observation_size)
    assert by_observations.in_keys == [("agent", "observation")]


def test_intent_motions_are_seeded_distinct_and_inside_the_margin():
    from baselines.rl.marl import INTENT_MARGIN, intent_motions
    from imitation_env.motions import same_motion_threshold
    from imitation_env.noise import Noise

    config = MarlConfig(intents=8, num_samples=10, seed=3)
    motions = intent_motions(config, groups=2)
    assert motions.shape == (2, 8, 6)
    assert np.abs(motions).max() <= INTENT_MARGIN
    np.testing.assert_array_equal(motions, intent_motions(config, groups=2))
    assert not np.array_equal(motions, intent_motions(MarlConfig(intents=8, seed=4), groups=2))
    assert not np.array_equal(motions[0], motions[1])  # each group invents its own
    # normalised units: the box spans about 2 m, so distinct draws lie far beyond theta
    gaps = np.linalg.norm(motions[0][:, None] - motions[0][None], axis=-1)
    assert gaps[np.triu_indices(8, 1)].min() > 0.2
    assert same_motion_threshold(Noise(), num_samples=10) < 0.2
    with pytest.raises(ValueError, match="intent_init"):
        MarlConfig(intents=1, intent_init=True)
    with pytest.raises(TypeError, match="intent_init"):
        MarlConfig(intent_init=1)
    with pytest.raises(TypeError, match="normalize_advantage"):
        MarlConfig(normalize_advantage=1)


def test_intent_init_makes_each_intent_demonstrate_its_motion():
    pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from baselines.rl.intent import IntentPolicy
    from baselines.rl.marl import (
        build_modules,
        fit_intents,
        intent_motions,
        intent_observations,
        population,
    )

    config = MarlConfig(intents=4, num_samples=10, num_games=10, shared=False)
    observations, intents = intent_observations(config)
    assert set(intents.tolist()) == {-1, 0, 1, 2, 3}
    actor, _ = build_modules(config, observations.shape[1])
    net = actor.module[0].module
    targets = intent_motions(config, config.num_agents)

    import torch

    def mean(obs):
        return torch.tanh(net(obs.unsqueeze(1).expand(-1, config.num_agents, -1))[0])

    residual = fit_intents(mean, net.parameters(), observations, intents, targets)
    assert residual < 0.02
    seats = population(actor, config)
    for index, seat in enumerate(seats.values()):
        assert isinstance(seat, IntentPolicy)
        for k in range(config.intents):
            demo = observations[intents == k][0]
            np.testing.assert_allclose(seat.actor(demo)[:6], targets[index, k], atol=0.05)


@pytest.mark.slow
def test_short_sb3_ippo_beats_random_on_held_out_seeds():
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("supersuit")
    from baselines.rl.marl import sb3_population, train_sb3

    config = MarlConfig(library="sb3", frames=8_000, num_samples=10, initial_scale=0.05)
    model, stats = train_sb3(config, chunk=4_096)
    assert stats["frames"] >= 8_000
    learned = measure(sb3_population(model, config), 1000, 100, num_samples=10)
    random = measure({f"agent_{i}": RandomPolicy() for i in range(2)}, 1000, 100, num_samples=10)
    assert learned["ground_truth_success"] > random["ground_truth_success"] + 0.3
    assert learned["distance"] < random["distance"] / 2


VECTOR_TORCHRL = MarlConfig(
    num_envs=8, frames=800, frames_per_batch=400, minibatch=200, num_samples=10, intents=4,
    num_games=10, epochs=2,
)  # fmt: skip


def test_torchrl_on_the_vector_env_counts_every_game():
    pytest.importorskip("torchrl")
    from baselines.rl.marl import make_env

    config = VECTOR_TORCHRL
    env, game = make_env(config, 0)
    assert env.rollout(100, break_when_any_done=False).batch_size == (8, 100)
    # 4 phases a game: 25 games per copy, those that end an episode (in final_info) too
    assert game.totals["games"] == 8 * 25
    assert game.totals["distance"] > 0.0
    with pytest.raises(ValueError, match="multiple of num_envs"):
        MarlConfig(num_envs=3, frames_per_batch=400, minibatch=200)


def test_the_vector_envs_threads_give_the_same_rollout():
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from baselines.rl.marl import make_env

    rollouts = []
    for num_threads in (1, 2):
        env, game = make_env(dataclasses.replace(VECTOR_TORCHRL, num_threads=num_threads), 0)
        assert game.env.num_threads == num_threads
        torch.manual_seed(3)
        rollouts.append((env.rollout(60, break_when_any_done=False), dict(game.totals)))
    (one, one_totals), (two, two_totals) = rollouts
    assert one_totals == two_totals
    assert one_totals["games"] > 0
    keys = one.keys(include_nested=True, leaves_only=True)
    assert sorted(keys, key=str) == sorted(two.keys(include_nested=True, leaves_only=True), key=str)
    for key in keys:
        assert torch.equal(one[key], two[key]), key


@pytest.mark.slow
def test_torchrl_on_the_vector_env_trains_in_steps_of_every_copy_and_repeats_itself():
    pytest.importorskip("torchrl")
    from baselines.rl.marl import train

    config = VECTOR_TORCHRL
    _, _, stats = train(config)
    assert [p["frames"] for p in stats["curve"]] == [400, 800]  # steps of all 8 copies
    again = train(config)[2]["curve"]
    assert [(p["bits_per_game"], p["distance"]) for p in again] == [
        (p["bits_per_game"], p["distance"]) for p in stats["curve"]
    ]


@pytest.mark.slow
def test_torchrl_on_the_acting_seats_stream_trains_one_row_per_copy_and_repeats_itself(tmp_path):
    pytest.importorskip("torchrl")
    from baselines.rl.marl import load_population, population, save, train

    config = dataclasses.replace(VECTOR_TORCHRL, seats="acting", intents=4, intent_init=True)
    actor, critic, stats = train(config)
    assert [p["frames"] for p in stats["curve"]] == [400, 800]
    assert stats["intent_motions_end"] is not None
    assert actor.module[0].module[0].n_agents == 1  # one network row: the acting seat's
    again = train(config)[2]["curve"]
    assert [(p["bits_per_game"], p["distance"]) for p in again] == [
        (p["bits_per_game"], p["distance"]) for p in stats["curve"]
    ]
    first = rollout(population(actor, config), 1000, 20, num_samples=10)
    loaded, _ = load_population(save(tmp_path / "model.pt", actor, critic, config))
    np.testing.assert_array_equal(
        first["distance"], rollout(loaded, 1000, 20, num_samples=10)["distance"]
    )


@pytest.mark.slow
def test_sb3_on_the_vector_envs_acting_seats_counts_environment_steps_and_repeats_itself():
    pytest.importorskip("stable_baselines3")
    from baselines.rl.marl import VECTOR_ROLLOUT, sb3_population, train_sb3

    config = MarlConfig(
        library="sb3", num_envs=16, frames=4_096, num_samples=10, intents=4, intent_init=True,
        similarity=1.0, initial_scale=0.05,
    )  # fmt: skip
    model, stats = train_sb3(config, chunk=2_048)
    assert model.n_steps * config.num_envs == VECTOR_ROLLOUT
    assert stats["frames"] == 4_096  # one acting seat per step of a copy: frames are its steps
    assert [p["frames"] for p in stats["curve"]] == [2_048, 4_096]
    assert stats["intent_fit_residual"] is not None
    again = train_sb3(config, chunk=2_048)[1]["curve"]
    assert [(p["bits_per_game"], p["distance"]) for p in again] == [
        (p["bits_per_game"], p["distance"]) for p in stats["curve"]
    ]
    assert sorted(sb3_population(model, config)) == ["agent_0", "agent_1"]
    with pytest.raises(ValueError, match="num_envs"):
        MarlConfig(library="sb3", num_envs=4, identity=True)


@pytest.mark.slow
def test_short_sb3_ippo_with_intent_init_earns_bits_with_a_shared_repertoire(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("supersuit")
    from stable_baselines3 import PPO

    from baselines.rl.marl import sb3_population, train_sb3

    config = MarlConfig(
        library="sb3",
        frames=20_480,
        intents=8,
        intent_init=True,
        similarity=1.0,
        num_samples=10,
        initial_scale=0.05,
    )
    model, stats = train_sb3(config)
    assert stats["intent_fit_residual"] < 0.02
    learned = measure(sb3_population(model, config), 1000, 300, last=150, num_samples=10)
    random_play = {f"agent_{i}": RandomPolicy() for i in range(2)}
    random = measure(random_play, 1000, 300, last=150, num_samples=10)
    # measured by hand with the same arguments: 1.94 bits, 8 motions, CV 0.000 against ECV 0.74;
    # random play 0 bits
    assert learned["bits"] > random["bits"] + 0.5
    assert learned["motions"] > 1
    assert learned["cv"] < learned["ecv"]
    model.save(tmp_path / "model")
    loaded = sb3_population(PPO.load(tmp_path / "model", device="cpu"), config)
    again = measure(loaded, 1000, 300, last=150, num_samples=10)
    assert again["bits"] == learned["bits"]
    beside_the_papers = {"agent_0": loaded["agent_0"], "agent_1": make_learner("imitator")}
    mixed = rollout(beside_the_papers, 1001, 20, num_samples=10)
    assert mixed["games"] == 20


@pytest.mark.slow
@pytest.mark.parametrize(
    ("changes", "distances", "actor_sum"),
    [
        pytest.param({}, [0.6957575808525589, 0.6700733285249642], 6.043291071837302, id="ippo"),
        pytest.param(
            dict(intent_init=True, intents=4, shared=False, critic="mappo", num_agents=3),
            [1.1535535579447593, 1.0360087020367528],
            11.685503569999128,
            id="mappo-intent-init",
        ),
    ],
)
def test_torchrl_training_gives_the_same_numbers_for_the_same_seed(changes, distances, actor_sum):
    """train's steps (collector, loss, PPO update, batch statistics) draw the seed's streams in
    one order: the numbers below were measured before train was split into them, without
    advantage normalisation (then the only loss). A tolerance of 1e-6 relative leaves room for
    another CPU's kernels (a machine with other vector instructions differed by 2e-8 after two
    updates), none for a step drawn in another order (that draws other numbers altogether)."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from baselines.rl.marl import train

    torch.set_num_threads(1)
    config = MarlConfig(
        library="torchrl", frames=400, frames_per_batch=200, minibatch=100, epochs=1,
        num_samples=10, normalize_advantage=False, **changes,
    )  # fmt: skip
    actor, _, stats = train(config)
    assert [p["frames"] for p in stats["curve"]] == [200, 400]
    assert [p["distance"] for p in stats["curve"]] == pytest.approx(distances, rel=1e-6)
    total = float(sum(t.double().sum() for t in actor.parameters()))
    assert total == pytest.approx(actor_sum, rel=1e-6)
    assert (stats["intent_fit_residual"] is None) == (not config.intent_init)


@pytest.mark.slow
def test_torchrl_population_saves_loads_and_plays_with_the_papers_agents(tmp_path):
    pytest.importorskip("torchrl")
    from baselines.rl.marl import load_population, population, save, train

    config = MarlConfig(
        critic="mappo",
        shared=False,
        frames=1_000,
        frames_per_batch=1_000,
        minibatch=500,
        epochs=1,
        num_samples=10,
        num_games=10,
    )
    actor, critic, stats = train(config)
    assert stats["frames"] == 1_000
    path = save(tmp_path / "model.pt", actor, critic, config)
    loaded, loaded_config = load_population(path)
    assert loaded_config == config
    first = rollout(population(actor, config), 1000, 20, num_samples=10)
    again = rollout(loaded, 1000, 20, num_samples=10)
    np.testing.assert_array_equal(first["distance"], again["distance"])
    mixed = rollout(
        {"agent_0": loaded["agent_0"], "agent_1": make_learner("imitator")},
        1001,
        20,
        num_samples=10,
    )
    assert mixed["games"] == 20


# torch first and one thread, as the training scripts do, and torch's count read (as libraries do:
# it initialises torch's OpenMP state); then a measure, the process's first numba threading call,
# with two numba threads available (NUMBA_NUM_THREADS): numba's OpenMP pool shares torch's libgomp
_MEASURE_NEXT_TO_TORCH = """
import torch
torch.set_num_threads(1)
assert torch.get_num_threads() == 1
import numba
from baselines.agents.learners import make_learner
from baselines.reproduction.population import measure
policies = {f"agent_{i}": make_learner("imitator") for i in range(2)}
result = measure(policies, seed=3, num_games=300, last=200, num_samples=10)
assert result["cv"] is not None, result
print(torch.get_num_threads(), numba.get_num_threads())
"""


def test_a_measure_leaves_the_torch_thread_count_of_its_process_alone():
    pytest.importorskip("torch")
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run(
        [sys.executable, "-c", _MEASURE_NEXT_TO_TORCH],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert done.stdout.split() == ["1", "2"], done.stdout + done.stderr


class _Planted:
    """An object whose unpickling would create the file ``path`` (a crafted checkpoint)."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (str(self.path), "w"))


def test_a_crafted_checkpoint_is_refused_and_its_code_never_runs(tmp_path):
    torch = pytest.importorskip("torch")
    from baselines.rl.marl import load_population

    marker = tmp_path / "ran"
    path = tmp_path / "model.pt"
    torch.save({"actor": _Planted(marker), "critic": {}, "config": {}}, path)
    with pytest.raises(ValueError, match="not a population checkpoint"):
        load_population(path)
    assert not marker.exists()


@pytest.mark.parametrize(
    "content",
    [b"not a checkpoint", b"", {"actor": {}}, [1, 2], {"actor": 1, "critic": 2, "config": 3}],
)
def test_a_file_that_is_no_checkpoint_gets_a_clear_error(tmp_path, content):
    torch = pytest.importorskip("torch")
    from baselines.rl.marl import read_checkpoint

    path = tmp_path / "model.pt"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        torch.save(content, path)
    with pytest.raises(ValueError, match=f"{path}: not a population checkpoint"):
        read_checkpoint(path)


def test_a_saved_checkpoint_reads_back_with_weights_only(tmp_path):
    torch = pytest.importorskip("torch")
    from dataclasses import asdict

    from baselines.rl.marl import read_checkpoint, save

    actor, critic = torch.nn.Linear(3, 2), torch.nn.Linear(4, 1)
    config = MarlConfig(similarity_end=0.1, log_dir="runs")
    saved = read_checkpoint(save(tmp_path / "model.pt", actor, critic, config))
    assert saved["config"] == asdict(config)
    assert MarlConfig(**saved["config"]) == config
    torch.testing.assert_close(saved["actor"]["weight"], actor.state_dict()["weight"])
    torch.testing.assert_close(saved["critic"]["bias"], critic.state_dict()["bias"])


def test_a_checkpoint_saved_under_the_configs_earlier_field_names_loads(tmp_path):
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from dataclasses import asdict

    from baselines.rl.marl import build_modules, load_population, make_env, spec_sizes

    config = MarlConfig(num_agents=3, num_games=7, intents=2, num_samples=10)
    observation_size, state_size = spec_sizes(make_env(config, 0)[0])
    actor, critic = build_modules(config, observation_size, state_size=state_size)
    earlier = asdict(config)
    earlier["agents"], earlier["games_per_episode"] = (
        earlier.pop("num_agents"),
        earlier.pop("num_games"),
    )
    path = tmp_path / "old.pt"
    torch.save(
        {"actor": actor.state_dict(), "critic": critic.state_dict(), "config": earlier}, path
    )
    population, loaded = load_population(path)
    assert loaded == config
    assert sorted(population) == ["agent_0", "agent_1", "agent_2"]


def test_logging_a_loss_does_not_warn_about_requires_grad():
    torch = pytest.importorskip("torch")
    import warnings

    from baselines.rl.marl import scalar

    loss = (torch.ones(3, requires_grad=True) * 2.0).sum()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        float(loss)
    if not any("requires_grad" in str(w.message) for w in caught):
        pytest.skip("this torch does not warn on float() of a tensor that requires grad")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert scalar(loss) == 6.0


def test_a_minibatch_whose_gradient_is_not_finite_takes_no_step_and_is_counted():
    torch = pytest.importorskip("torch")
    from baselines.rl.marl import ppo_update

    weight = torch.nn.Parameter(torch.ones(1))
    # an infinite loss, a NaN loss and a finite loss (0) with an infinite gradient, each followed
    # by a good one
    objectives = iter(["inf", "good", "nan", "good", "sqrt", "good"])

    class Loss:
        critic_network_params = target_critic_network_params = None

        def value_estimator(self, batch, params, target_params):
            pass

        def __call__(self, sample):
            kind = next(objectives)
            if kind == "sqrt":
                objective = torch.sqrt(weight.sum() - weight.sum().detach())
            else:
                objective = {"inf": float("inf"), "nan": float("nan"), "good": 1.0}[
                    kind
                ] * weight.sum()
            zero = torch.zeros(())
            return {"loss_objective": objective, "loss_critic": zero, "loss_entropy": zero}

        def parameters(self):
            return [weight]

    class Buffer:
        def extend(self, batch):
            pass

        def sample(self):
            return None

    class Batch:
        def reshape(self, *shape):
            return self

    config = MarlConfig(frames_per_batch=200, minibatch=100, epochs=3)  # 6 minibatches
    optimiser = torch.optim.SGD([weight], lr=0.5)
    skipped = [0]
    ppo_update(config, Loss(), optimiser, Buffer(), Batch(), skipped)
    assert skipped == [3]
    # three steps of 0.5 from 1.0 (each gradient clipped to norm 1), none from the other three
    assert float(weight) == pytest.approx(-0.5, abs=1e-5)
    assert torch.isfinite(weight).all()


@pytest.mark.parametrize("normalize", [True, False])
def test_acting_seats_keep_only_the_acting_advantages(normalize):
    torch = pytest.importorskip("torch")
    from tensordict import TensorDict

    from baselines.rl.marl import acting_advantages

    advantage = torch.arange(12, dtype=torch.float32).reshape(2, 3, 2, 1)
    active = torch.zeros(2, 3, 2, 1, dtype=torch.bool)
    active[..., 0, 0] = torch.tensor([[True, False, True], [False, True, True]])
    active[..., 1, 0] = ~active[..., 0, 0]  # one acting seat a step
    batch = TensorDict({"advantage": advantage, ("agent", "active"): active}, batch_size=(2, 3))
    acting_advantages(batch, normalize)
    kept = batch.get("advantage")
    assert (kept[~active] == 0).all()
    acting = kept[active]
    if normalize:
        assert float(acting.mean()) == pytest.approx(0.0, abs=1e-6)
        assert float(acting.std(unbiased=False)) == pytest.approx(1.0, rel=1e-5)
    else:
        assert torch.equal(acting, advantage[active])


def test_sb3_training_writes_nothing_outside_its_log_dir(tmp_path, monkeypatch):
    # SB3 without a logger of its own makes an empty folder in the temporary directory at every
    # learn(); with no log_dir the model writes nowhere.
    pytest.importorskip("stable_baselines3")
    import tempfile

    from baselines.rl.marl import sb3_model

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    model, _ = sb3_model(MarlConfig(library="sb3", num_envs=4, num_samples=10))
    model.learn(64)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("SB3-")] == []
