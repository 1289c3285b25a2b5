"""The game's settings: one frozen dataclass, :class:`GameConfig`, with defaults, checks and docs.

Every environment of :mod:`imitation_env.imitation_game_v0` is built from a :class:`GameConfig`:
``raw_env``, ``env`` and ``parallel_env`` take its fields as keyword arguments (the same names, the
same defaults, checked here and nowhere else), and ``imitation_game_v0.make(config)`` takes the
config itself. ``render_mode`` is not a setting of the game but of how it is shown, so it is not a
field.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any, get_args

from imitation_env import checks
from imitation_env.flat import FRAMES
from imitation_env.motions import DISCRIMINATION_WINDOW
from imitation_env.noise import NoiseMode
from imitation_env.vision import LAYOUTS, Layout

__all__ = [
    "ACTION_TYPES",
    "FRAMES",
    "LAYOUTS",
    "MAX_DISCRIMINATION_WINDOW",
    "MAX_INTENTS",
    "MAX_NUM_AGENTS",
    "MAX_NUM_SAMPLES",
    "NOISE_MODES",
    "OBS_TYPES",
    "PAIRINGS",
    "REWARDS",
    "GameConfig",
    "checked_arguments",
    "checked_seed",
]

REWARDS = ("verdict", "similarity", "discrimination")
PAIRINGS = ("random", "fixed")
NOISE_MODES: tuple[str, ...] = get_args(NoiseMode)
OBS_TYPES = ("dict", "flat")
ACTION_TYPES = ("metres", "normalized")

MAX_NUM_AGENTS = 1000
"""The largest population the environment accepts (a reset draws a camera and a stream per agent)."""
MAX_NUM_SAMPLES = 2000
"""The largest ``num_samples`` (T) accepted: a game computes DTW in O(T^2) (see
``benchmarks/bench_dtw.py`` for what that costs)."""
MAX_INTENTS = 1024
"""The largest ``intents`` accepted (each adds an observation component; the discrimination
reward's window of W tells apart at most (W + 1) // 2 repeated motions, 16 by default, so a policy
never needs more than a few dozen)."""
MAX_DISCRIMINATION_WINDOW = 256
"""The largest ``discrimination_window`` accepted: 128 repeated motions, 7 bits (each initiator
keeps 2 (W + 1) trajectories and their same-motion relation, (W + 1)^2 bits)."""


@dataclass(frozen=True)
class GameConfig:
    """The settings of one imitation game environment (defaults: the paper's game of section 3).

    Building one checks every field: a value of the wrong type raises ``TypeError``, one out of
    range ``ValueError``, both naming the field (booleans must be ``bool`` or ``numpy.bool_``,
    integers any integral type but a bool, numbers any real type but a bool). The stored values
    are plain Python ones. ``dataclasses.replace(config, field=value)`` (or
    :meth:`replace`) makes a checked variant.
    """

    num_agents: int = 2
    """Population size N, 2 to :data:`MAX_NUM_AGENTS`."""
    feedback: bool = True
    """True: the game of section 3 (the imitator observes the verdict); False: section 5.2."""
    calibrated: bool = True
    """Whether every agent knows its camera's transform (False: section 5, uncalibrated)."""
    num_games: int = 10000
    """Games per episode (>= 1; the paper's runs are 10000 games)."""
    num_samples: int = 50
    """T, the samples of every trajectory, 2 to :data:`MAX_NUM_SAMPLES` (DTW costs O(T^2))."""
    execution_noise: float = 0.05
    """Execution noise level (>= 0; the paper's "noise (e.g. 5%)"), read by ``noise_mode``."""
    observation_noise: float = 0.05
    """Observation noise level (>= 0), read by ``noise_mode``."""
    noise_mode: NoiseMode = "physical"
    """How a level becomes metres: ``"physical"``, ``"range"``, ``"relative"`` or ``"stereo"``
    (:mod:`imitation_env.noise`)."""
    reward: str = "verdict"
    """``"verdict"`` (the paper's signal), ``"similarity"`` or ``"discrimination"``."""
    pairing: str = "random"
    """``"random"``: the paper's random pair every game; ``"fixed"`` (two agents only):
    ``agent_0`` always initiates, ``agent_1`` always imitates."""
    obs_type: str = "dict"
    """``"dict"`` (the paper's interface) or ``"flat"`` (one ``Box`` for MARL libraries)."""
    action_type: str = "metres"
    """``"metres"`` (the action box) or ``"normalized"`` (``Box(-1, 1)``, clipped)."""
    frame: str | None = None
    """The flat trajectory's frame, ``"action"`` or ``"camera"`` (``obs_type="flat"`` only);
    None: ``"action"`` when calibrated, else ``"camera"``."""
    max_cycles: int | None = None
    """Truncate after this many steps (>= 1), or None: ``num_games`` alone ends the episode."""
    intents: int = 0
    """M, 0 to :data:`MAX_INTENTS`: when > 0 the initiator observes in ``DEMONSTRATE`` a one-hot of
    an intent drawn uniformly in ``[0, M)`` once per game (the random draw a learned initiator
    needs to demonstrate more than one motion); 0: no intent, the spaces of the other options."""
    similarity: float = 0.0
    """The similarity shaping's weight w (1 / m, finite, >= 0; ``reward="discrimination"`` only):
    both players' reward at the step that ends a game also gets ``-w * distance`` (m)."""
    similarity_end: float | None = None
    """The weight the shaping anneals to (finite, >= 0), linearly over ``similarity_horizon``
    steps; None: ``similarity`` throughout."""
    similarity_horizon: int = 1
    """The steps (>= 1) over which the weight moves from ``similarity`` to ``similarity_end``,
    counted over the environment's life (every reset), not per episode."""
    discrimination_window: int = DISCRIMINATION_WINDOW
    """W, the initiator's recent executed demonstrations the discrimination reward clusters
    (``reward="discrimination"`` only), 1 to :data:`MAX_DISCRIMINATION_WINDOW`: its bits can tell
    apart at most ``(W + 1) // 2`` repeated motions (``log2`` of that: 4 bits at the default 32)."""
    layout: Layout = "shared"
    """Where the arms and heads stand (:mod:`imitation_env.vision`): ``"shared"``, every base and
    head at the same place; ``"facing"``, the robots around a table, each head above its own base."""

    def __post_init__(self) -> None:
        for name, value in self._checked().items():
            object.__setattr__(self, name, value)

    def _checked(self) -> dict[str, Any]:
        """Every field checked and normalised; raises before anything is stored."""
        optional_frame = self.frame
        result = {
            "num_agents": checks.integer("num_agents", self.num_agents, 2, MAX_NUM_AGENTS),
            "feedback": checks.boolean("feedback", self.feedback),
            "calibrated": checks.boolean("calibrated", self.calibrated),
            "num_games": checks.integer("num_games", self.num_games, 1),
            "num_samples": checks.integer("num_samples (T)", self.num_samples, 2, MAX_NUM_SAMPLES),
            "execution_noise": checks.number("execution_noise", self.execution_noise, 0.0),
            "observation_noise": checks.number("observation_noise", self.observation_noise, 0.0),
            "noise_mode": checks.choice("noise_mode", self.noise_mode, NOISE_MODES),
            "reward": checks.choice("reward", self.reward, REWARDS),
            "pairing": checks.choice("pairing", self.pairing, PAIRINGS),
            "obs_type": checks.choice("obs_type", self.obs_type, OBS_TYPES),
            "action_type": checks.choice("action_type", self.action_type, ACTION_TYPES),
            "frame": None
            if optional_frame is None
            else checks.choice("frame", optional_frame, FRAMES),
            "max_cycles": None
            if self.max_cycles is None
            else checks.integer("max_cycles", self.max_cycles, 1),
            "intents": checks.integer("intents", self.intents, 0, MAX_INTENTS),
            "similarity": checks.number("similarity", self.similarity, 0.0),
            "similarity_end": None
            if self.similarity_end is None
            else checks.number("similarity_end", self.similarity_end, 0.0),
            "similarity_horizon": checks.integer("similarity_horizon", self.similarity_horizon, 1),
            "discrimination_window": checks.integer(
                "discrimination_window", self.discrimination_window, 1, MAX_DISCRIMINATION_WINDOW
            ),
            "layout": checks.choice("layout", self.layout, LAYOUTS),
        }
        if result["pairing"] == "fixed" and result["num_agents"] != 2:
            raise ValueError(f'pairing="fixed" needs num_agents=2, got {result["num_agents"]}')
        if result["frame"] is not None and result["obs_type"] != "flat":
            raise ValueError(
                f'frame applies to obs_type="flat" only, got frame={result["frame"]!r}'
            )
        if result["frame"] == "action" and not result["calibrated"]:
            raise ValueError(
                'frame="action" needs calibrated=True (an uncalibrated agent cannot map what it '
                'sees to its action frame); use frame="camera"'
            )
        window = result["discrimination_window"]
        if window != DISCRIMINATION_WINDOW and result["reward"] != "discrimination":
            raise ValueError(
                'discrimination_window applies to reward="discrimination" only, got '
                f"reward={result['reward']!r}"
            )
        shaping = result["similarity"] != 0.0 or result["similarity_end"] not in (None, 0.0)
        if shaping and result["reward"] != "discrimination":
            raise ValueError(
                'similarity shaping (similarity, similarity_end) applies to reward="discrimination" '
                f"only, got reward={result['reward']!r}"
            )
        return result

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Return the names of the settings, in the order of the environments' signatures."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> GameConfig:
        """Return the config of these keyword arguments (the rest default).

        An unknown name raises ``TypeError`` listing the valid ones (a dataclass's own error
        does not list them).
        """
        unknown = sorted(set(kwargs) - set(cls.field_names()))
        if unknown:
            raise TypeError(
                f"unknown argument(s) {unknown}; expected some of {list(cls.field_names())}"
            )
        return cls(**kwargs)

    def replace(self, **changes: Any) -> GameConfig:
        """Return a checked copy with ``changes`` (unknown names raise ``TypeError``)."""
        unknown = sorted(set(changes) - set(self.field_names()))
        if unknown:
            raise TypeError(
                f"unknown argument(s) {unknown}; expected some of {list(self.field_names())}"
            )
        return replace(self, **changes)

    def similarity_weight(self, step: int) -> float:
        """Return the shaping weight (1 / m) of the environment's step ``step`` (0 first).

        ``similarity + (similarity_end - similarity) * min(1, step / similarity_horizon)``:
        ``similarity`` at step 0, ``similarity_end`` from step ``similarity_horizon`` on.
        """
        end = self.similarity if self.similarity_end is None else self.similarity_end
        progress = min(1.0, step / self.similarity_horizon)
        return self.similarity + (end - self.similarity) * progress

    def as_kwargs(self) -> dict[str, Any]:
        """Return the settings as a dict of keyword arguments (plain values, JSON-ready)."""
        return asdict(self)


def checked_arguments(**arguments: Any) -> dict[str, Any]:
    """Return the given environment arguments checked and normalised to plain Python values.

    The arguments not given take their defaults for the checks that relate fields (``frame``
    with ``obs_type``, ...). Raises as :class:`GameConfig` does; it changes nothing.
    """
    config = GameConfig.from_kwargs(**arguments)
    return {name: getattr(config, name) for name in arguments}


def checked_seed(seed: Any) -> int | None:
    """Return a reset seed as an int (or None); TypeError/ValueError unless an integer >= 0.

    Any integral type is accepted (numpy integers included), a bool is not.
    """
    return None if seed is None else checks.integer("seed", seed, 0)
