"""The game itself, shared by the AEC and the parallel environment: phases, turns, what is seen.

:class:`Game` holds one episode of the protocol that :mod:`imitation_env.imitation_game_v0`
specifies: it draws the pairs, executes and observes the motions through the agents' bodies,
computes the rewards, and encodes the observations and the global state. The PettingZoo classes
(:mod:`~imitation_env.imitation_game.aec`, :mod:`~imitation_env.imitation_game.parallel`) only
turn its steps into their APIs.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from imitation_env import dtw
from imitation_env.body import ACTION_SIZE, Body
from imitation_env.flat import OBSERVATION_LIMIT, RoleCodec
from imitation_env.imitation_game.actions import ActionReader, action_bounds
from imitation_env.imitation_game.config import GameConfig, checked_seed
from imitation_env.imitation_game.kernels import pair_of, state_into
from imitation_env.motions import RecentDemonstrations, same_motion_threshold
from imitation_env.noise import Noise
from imitation_env.protocol import VERDICT_INDEX, Phase, Verdict
from imitation_env.robot import Arm
from imitation_env.seeding import child_seed, named_stream
from imitation_env.vision import OBSERVATION_BOUND, Camera, placements, random_pose

__all__ = ["INTENT_STREAM", "Game", "GameRecord", "intent_stream"]

INTENT_STREAM = 0x17E
"""The name of the intents' stream (:func:`~imitation_env.seeding.named_stream`): ``reset(seed)``
also seeds the game's own stream, and the same seed must not give the intents the numbers of the
game's cameras and noise. The name the intents had when a baseline wrapper drew them, so that the
same seeds draw the same intents."""


def intent_stream(seed: int) -> np.random.Generator:
    """Return the intents' stream of ``seed``: :func:`~imitation_env.seeding.named_stream` of
    :data:`INTENT_STREAM` (the game's and the vector env's resets both seed it so)."""
    return named_stream(seed, INTENT_STREAM)


# Module-level aliases of the phases the step path compares against (enum attribute lookups cost
# more than the comparisons themselves); the members are singletons, so ``is`` is exact.
_IDLE, _DEMONSTRATE, _IMITATE, _JUDGE, _FEEDBACK = (
    Phase.IDLE,
    Phase.DEMONSTRATE,
    Phase.IMITATE,
    Phase.JUDGE,
    Phase.FEEDBACK,
)
_CAMERA_TRANSLATION = 0.5  # metres: how far a random camera's origin may sit from the world's


def _verdict(success: bool) -> Verdict:
    """Return the verdict observation of a judged game."""
    return Verdict.SUCCESS if success else Verdict.FAILURE


@dataclass
class GameRecord:
    """What happened in one game, world frame unless said otherwise (None: not happened yet).

    ``env.unwrapped.current_game()`` returns a copy of the game being played.
    """

    index: int
    initiator: str
    imitator: str
    motion: np.ndarray | None = None  # commanded by the initiator, (6,) metres, action frame
    demonstration: np.ndarray | None = None  # executed by the initiator, (T, 3) world
    imitation: np.ndarray | None = None  # executed by the imitator, (T, 3) world
    o1: np.ndarray | None = None  # the demonstration in the imitator's camera frame
    o2: np.ndarray | None = None  # the imitation in the initiator's camera frame
    distance: float = float("nan")
    success: bool | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    intent: int | None = None  # the initiator's intent in [0, intents); None when intents=0

    def info(self) -> dict[str, Any]:
        """Return the info of the finished game (see imitation_env.imitation_game_v0, Infos)."""
        info = {
            "game": self.index,
            "initiator": self.initiator,
            "imitator": self.imitator,
            "success": bool(self.success),
            "distance": float(self.distance),
            **self.extra,
        }
        if self.intent is not None:
            info["intent"] = self.intent
        return info


def _recorded(value: np.ndarray | None, what: str, phase: Phase) -> np.ndarray:
    """Return ``value``, what an earlier phase of this game recorded; RuntimeError if it did not."""
    if value is None:
        raise RuntimeError(f"phase {phase.name} needs the game's {what}, which was never recorded")
    return value


def _recorded_intent(intent: int | None) -> int:
    """Return the game's intent; RuntimeError if none was drawn (``intents=0``)."""
    if intent is None:
        raise RuntimeError("the game has no intent: the environment was built with intents=0")
    return intent


class Game:
    """One episode of the imitation game (see :mod:`imitation_env.imitation_game_v0`)."""

    def __init__(self, config: GameConfig) -> None:
        if not isinstance(config, GameConfig):
            raise TypeError(f"config must be a GameConfig, got {type(config).__name__}")
        self.config = config
        self.num_agents = config.num_agents
        self.feedback = config.feedback
        self.calibrated = config.calibrated
        self.num_games = config.num_games
        self.num_samples = config.num_samples
        self.reward = config.reward
        self.pairing = config.pairing
        self.execution_noise = Noise(config.execution_noise, config.noise_mode)
        self.observation_noise = Noise(config.observation_noise, config.noise_mode)
        # the discrimination reward's same-motion threshold (m), tied to the execution noise
        self.motion_threshold = (
            same_motion_threshold(self.execution_noise, self.num_samples)
            if self.reward == "discrimination"
            else None
        )
        self.recent: dict[str, RecentDemonstrations] = {}
        self.agents = [f"agent_{i}" for i in range(self.num_agents)]
        self._agent_names = frozenset(self.agents)
        self._agent_index = {agent: i for i, agent in enumerate(self.agents)}
        self.arm = Arm()
        self.placements = placements(config.layout, self.num_agents)
        # The bases stand apart (the "facing" layout): each arm executes in its own base frame.
        self.placed = not all(placement.shared for placement in self.placements)
        self.intents = config.intents
        parts: dict[str, spaces.Space] = {
            "phase": spaces.Discrete(len(Phase)),
            "trajectory": spaces.Box(
                -OBSERVATION_BOUND, OBSERVATION_BOUND, (self.num_samples, 3), dtype=np.float32
            ),
            "verdict": spaces.Discrete(len(Verdict)),
        }
        if self.intents:
            parts["intent"] = spaces.Box(0.0, 1.0, (self.intents,), dtype=np.float32)
        self.observation_space: spaces.Dict | spaces.Box = spaces.Dict(parts)
        # Unseeded until a reset with a seed, as the game's stream (None: no intents, no stream).
        self.intent_rng: np.random.Generator | None = (
            np.random.default_rng() if self.intents else None
        )
        # The shaping's weights are those of the env's steps counted over every reset.
        self.shaped = config.similarity != 0.0 or config.similarity_end not in (None, 0.0)
        self.lifetime_steps = 0
        self._zeros = np.zeros((self.num_samples, 3), dtype=np.float32)
        self._no_points = np.zeros((self.num_samples, 3))
        self._no_motion = np.zeros(ACTION_SIZE)
        self.obs_type = config.obs_type
        self.action_type = config.action_type
        self.max_cycles = config.max_cycles
        # A step limit no episode reaches stands for "no max_cycles": one comparison either way.
        self.step_limit = np.iinfo(np.int64).max if self.max_cycles is None else self.max_cycles
        self.steps = 0
        frame = config.frame
        self.frame = frame if frame is not None else ("action" if self.calibrated else "camera")
        # One codec for every agent: the env passes each agent's remembered motion explicitly.
        metres_space = spaces.Box(*action_bounds(self.arm), dtype=np.float32)
        self.codec = RoleCodec(
            "any", self.num_samples, metres_space, self.frame, intents=self.intents
        )
        self.actions = ActionReader(self.action_type, self.codec, self._phase_name)
        self._low, self._span = self.codec.kernel_arguments()[:2]
        self.action_space = self.actions.space
        self.metres_space = metres_space
        # What an agent observes and how its action is read, bound once for the env's modes so
        # that the default (Dict, metres) path keeps its one method call.
        self.observe: Callable[[str], dict[str, Any] | np.ndarray] = self.observation
        self.game_action: Callable[[str, Any], np.ndarray] = self.actions.read
        self.dict_observation: Callable[[str], dict[str, Any]] = self.observation
        if self.intents:
            self.observe = self.dict_observation = self.intent_observation
        if self.obs_type == "flat":
            self.observation_space = self.codec.observation_space
            self.observe = self.flat_observation
        # Unseeded until a reset with a seed: a reset without one keeps drawing from this stream.
        self.np_random: np.random.Generator = seeding.np_random(None)[0]
        self.bodies: dict[str, Body] = {}
        self.phase = Phase.IDLE
        self.record: GameRecord | None = None
        self.last_record: GameRecord | None = None
        self.games_played = 0
        # The agent whose action the current phase reads (the imitator in FEEDBACK); None when
        # nobody acts (before the first reset, once the episode is over). Kept up to date by
        # reset and advance, the only places that change the phase, the game or the counts: it is
        # read several times a step.
        self.acting_agent: str | None = None

    def _phase_name(self, agent: str) -> str:
        """The phase ``agent`` is in, by name, for error messages."""
        return self.phase.name if agent == self.acting_agent else "IDLE"

    # -- episode ---------------------------------------------------------------------------------

    def reset(self, seed: int | None, options: Mapping[str, Any] | None = None) -> None:
        """Draw the cameras and the bodies' streams from ``seed`` and start the first game.

        A bad ``seed`` or ``options`` raises before anything changes (see :func:`checked_seed`).
        """
        seed = checked_seed(seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
            if self.intents:
                self.intent_rng = intent_stream(seed)
        self.bodies = self.draw_bodies(self.np_random)
        if self.motion_threshold is not None:
            window = self.config.discrimination_window
            self.recent = {
                a: RecentDemonstrations(self.motion_threshold, window) for a in self.agents
            }
        self.games_played = 0
        self.steps = 0
        self.record = self.last_record = None
        self._start_game()
        self._update_turn()

    def draw_poses(self, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """Return, agent by agent, its camera's map from the world frame (``rotation`` (3, 3),
        ``translation`` (3,) m) and its own stream's seed, drawn from ``rng`` as :meth:`reset` draws
        them from the game's stream: agent by agent, the camera (``vision.random_pose``, as
        ``Camera.random`` draws it), then the seed (the same draws in every layout)."""
        return [(*random_pose(rng, _CAMERA_TRANSLATION), child_seed(rng)) for _ in self.agents]

    def draw_bodies(self, rng: np.random.Generator) -> dict[str, Body]:
        """Return every agent's body, from the draws of :meth:`draw_poses`: its camera, its own
        stream, standing at its place of the layout."""
        return {
            agent: Body(
                self.arm,
                Camera(rotation, translation),
                self.num_samples,
                self.execution_noise,
                self.observation_noise,
                self.calibrated,
                np.random.default_rng(seed),
                placement,
            )
            for agent, placement, (rotation, translation, seed) in zip(
                self.agents, self.placements, self.draw_poses(rng), strict=True
            )
        }

    @property
    def over(self) -> bool:
        """Whether the episode is over: ``num_games`` games played or ``max_cycles`` steps taken."""
        return self.games_played >= self.num_games or self.steps >= self.step_limit

    def _start_game(self) -> None:
        if self.pairing == "fixed":
            initiator, imitator = 0, 1
        else:
            # Two uniform doubles scaled to the sizes (an ordered pair of different agents, uniform
            # up to 2**-53): a fraction of the cost of rng.choice(n, 2, replace=False).
            first, second = self.np_random.random(2).tolist()
            initiator, imitator = pair_of(first, second, self.num_agents)
        self.record = GameRecord(self.games_played, self.agents[initiator], self.agents[imitator])
        if self.intent_rng is not None:
            # drawn once per game, when it starts: observing twice does not draw again
            self.record.intent = int(self.intent_rng.integers(self.intents))
        self.phase = Phase.DEMONSTRATE

    # -- turns -----------------------------------------------------------------------------------

    def playing(self) -> GameRecord:
        """Return the record of the game being played; RuntimeError before the first reset."""
        if self.record is None:
            raise RuntimeError("no game is being played: call reset() first")
        return self.record

    def _update_turn(self) -> None:
        record = self.record
        if record is None or self.games_played >= self.num_games or self.steps >= self.step_limit:
            self.acting_agent = None
        elif self.phase is _DEMONSTRATE or self.phase is _JUDGE:
            self.acting_agent = record.initiator
        else:
            self.acting_agent = record.imitator

    @property
    def actor(self) -> str:
        """The acting agent of the game being played; RuntimeError once the episode is over."""
        agent = self.acting_agent
        if agent is None:
            raise RuntimeError(
                "no agent acts now: the episode is over (or the env was never reset)"
            )
        return agent

    def observation(self, agent: str) -> dict[str, Any]:
        """Return what ``agent`` observes now (see imitation_env.imitation_game_v0)."""
        acting = self.acting_agent
        if agent != acting or acting is None:  # None: the episode is over, nobody acts
            if not isinstance(agent, str) or agent not in self._agent_names:
                raise ValueError(f"unknown agent {agent!r}; the agents are {self.agents}")
            return {"phase": 0, "trajectory": self._zeros.copy(), "verdict": 0}  # IDLE
        record = self.playing()
        phase = self.phase
        trajectory = self._zeros
        verdict = 0  # Verdict.NONE
        if phase is _IMITATE:
            trajectory = _recorded(record.o1, "O1", phase)
        elif phase is _JUDGE:
            trajectory = _recorded(record.o2, "O2", phase)
        elif phase is _FEEDBACK:
            verdict = 2 if record.success else 1  # Verdict.SUCCESS, Verdict.FAILURE
        return {"phase": int(phase), "trajectory": trajectory.copy(), "verdict": verdict}

    def intent_observation(self, agent: str) -> dict[str, Any]:
        """Return :meth:`observation` with the ``"intent"`` (``intents > 0``): float32 (M,), the
        one-hot of the game's intent for the initiator in ``DEMONSTRATE``, zeros otherwise."""
        observation = self.observation(agent)
        intent = np.zeros(self.intents, dtype=np.float32)
        if observation["phase"] == _DEMONSTRATE:
            intent[_recorded_intent(self.playing().intent)] = 1.0
        observation["intent"] = intent
        return observation

    def flat_observation(self, agent: str) -> np.ndarray:
        """Return ``agent``'s flat observation (``obs_type="flat"``, see imitation_env.imitation_game_v0)."""
        observation = self.dict_observation(agent)
        demonstrated = None
        if observation["phase"] == _JUDGE:
            # the judge's own commanded motion, normalised
            motion = _recorded(self.playing().motion, "motion", _JUDGE)
            demonstrated = self.codec.normalise_points(motion.reshape(2, 3)).ravel()
        return self.codec.encode(observation, self.bodies[agent], demonstrated)

    def state(self) -> np.ndarray:
        """Return the global state (float32, in ``state_space``; see imitation_env.imitation_game_v0)."""
        record = self.record
        judged = record if record is not None and record.success is not None else self.last_record
        verdict = Verdict.NONE if judged is None else _verdict(bool(judged.success))
        initiator = imitator = -1
        motion = demonstration = imitation = None
        if record is not None:
            initiator = self._agent_index[record.initiator]
            imitator = self._agent_index[record.imitator]
            motion, demonstration, imitation = record.motion, record.demonstration, record.imitation
        out = np.empty(self.state_space.shape, dtype=np.float32)
        no_points = self._no_points
        state_into(
            int(_IDLE if self.over else self.phase), initiator, imitator, self.num_agents,
            int(verdict), self.games_played, self.num_games, self.steps,
            0 if self.max_cycles is None else self.max_cycles,
            self._no_motion if motion is None else motion, motion is not None,
            no_points if demonstration is None else demonstration, demonstration is not None,
            no_points if imitation is None else imitation, imitation is not None,
            self._low, self._span, out,
        )  # fmt: skip
        return out

    @functools.cached_property
    def state_space(self) -> spaces.Box:
        """The ``Box`` of :meth:`state`: one-hots and progress in [0, 1], the rest in [-L, L].

        Built when first read: gymnasium formats a ``Box``'s bounds when it is made, which is
        costly for one of hundreds of unequal values, and most environments never read it
        (``benchmarks/bench_env.py``)."""
        flags = len(Phase) + 2 * self.num_agents + len(Verdict) + 1
        size = flags + ACTION_SIZE + 6 * self.num_samples
        low = np.full(size, -OBSERVATION_LIMIT, dtype=np.float32)
        high = np.full(size, OBSERVATION_LIMIT, dtype=np.float32)
        low[:flags], high[:flags] = 0.0, 1.0
        return spaces.Box(low, high, dtype=np.float32)

    def advance(self, action: np.ndarray) -> tuple[dict[str, float], dict[str, Any] | None]:
        """Apply the acting agent's (checked) action; return the rewards and the finished game's info.

        The info is ``None`` unless this action ended a game.
        """
        record = self.playing()
        rewards = dict.fromkeys(self.agents, 0.0)
        phase = self.phase
        finished = None
        self.steps += 1
        step = self.lifetime_steps
        self.lifetime_steps += 1
        if phase is _DEMONSTRATE:
            record.motion = action[:ACTION_SIZE]
            # One fused call: the initiator's execution (game stream) and the imitator's view.
            record.demonstration, record.o1 = self.bodies[record.initiator].perform(
                action[:ACTION_SIZE], self.bodies[record.imitator], self.np_random
            )
            self.phase = _IMITATE
        elif phase is _IMITATE:
            record.imitation, record.o2 = self.bodies[record.imitator].perform(
                action[:ACTION_SIZE], self.bodies[record.initiator], self.np_random
            )
            demonstration = _recorded(record.demonstration, "demonstration", phase)
            if self.reward == "discrimination":  # the judge measures D(d, m) too
                verdict = self.recent[record.initiator].judge(demonstration, record.imitation)
                record.distance = verdict.distance
                record.extra = {"ground_truth": verdict.success, "bits": verdict.bits}
                rewards[record.initiator] = rewards[record.imitator] = verdict.bits
            else:
                record.distance = dtw.distance(demonstration, record.imitation)
                if self.reward == "similarity":
                    rewards[record.initiator] = rewards[record.imitator] = -record.distance
            self.phase = _JUDGE
        elif phase is _JUDGE:
            record.success = bool(action[VERDICT_INDEX] > 0)
            if self.reward == "verdict":
                rewards[record.initiator] = rewards[record.imitator] = float(record.success)
            if self.feedback:
                self.phase = _FEEDBACK
            else:
                finished = self._end_game(record)
        else:  # FEEDBACK: the imitator has observed the verdict; its action is ignored
            finished = self._end_game(record)
        if finished is not None and self.shaped:
            weight = self.config.similarity_weight(step)
            if weight:
                for agent in (record.initiator, record.imitator):
                    rewards[agent] -= weight * finished["distance"]
        self._update_turn()
        return rewards, finished

    def _end_game(self, record: GameRecord) -> dict[str, Any]:
        info = record.info()
        self.last_record = record
        self.games_played += 1
        if self.over:
            self.phase = _IDLE
        else:
            self._start_game()
        return info

    # -- rendering -------------------------------------------------------------------------------

    def render_frame(self) -> np.ndarray:
        """Return an RGB picture (H, W, 3) uint8 of the arm and of the latest game's trajectories.

        The arm in the posture that ends the latest motion; in the ``"facing"`` layout every arm
        at its own base, the others at rest. Before the first demonstration, at rest and no
        trajectory.
        """
        # Imported here, not at the top: it loads matplotlib, which an env that never renders
        # (every training and reproduction run) does not need.
        from imitation_env.rendering import render_game

        # Every arm at its own base when the bases stand apart; one arm, whose base is the world
        # frame, otherwise.
        placed = self.placed
        bases = [placement.base for placement in self.placements] if placed else None
        # At rest: the posture that reaches the point of the workspace nearest its centre.
        centre = self.arm.reachable_point((self.arm.workspace_low + self.arm.workspace_high) / 2)
        rest = self.arm.inverse_kinematics(centre)
        record = self.record
        if record is None or record.demonstration is None:
            record = self.last_record  # between games: show the one just played
        if record is None or record.demonstration is None:
            joints = np.stack([rest] * self.num_agents) if placed else rest
            return render_game(self.arm, joints, None, None, "no game played yet", bases=bases)
        latest = record.imitation if record.imitation is not None else record.demonstration
        verdict = (
            "" if record.success is None else (" (success)" if record.success else " (failure)")
        )
        title = f"game {record.index}: {record.initiator} demonstrates, {record.imitator} imitates"
        if placed:  # the agent that moved last, at the end of its motion (its own base frame)
            performer = self.agents.index(
                record.imitator if record.imitation is not None else record.initiator
            )
            end = self.placements[performer].to_base(latest[-1])
            joints = np.stack(
                [
                    self.arm.inverse_kinematics(end) if agent == performer else rest
                    for agent in range(self.num_agents)
                ]
            )
        else:
            joints = self.arm.inverse_kinematics(latest[-1])
        return render_game(
            self.arm,
            joints,
            record.demonstration,
            record.imitation,
            title=title + verdict,
            bases=bases,
        )
