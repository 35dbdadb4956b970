"""The controller interface and the registry of controllers by name.

A controller maps what a seeker may know (its observation and a read-only ``BeliefView``:
seeker poses and the belief, never the true target) to an action of the env's action space.
Controllers are callables ``controller(observation, view) -> action``, so they plug into
``multiseek.SeekerEnv`` / ``TargetEnv`` as embedded policies.
"""

from __future__ import annotations

import inspect
import os
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import NDArray

from multiseek.actions import velocity_to_action
from multiseek.arrays import Floats
from multiseek.config import NumberRule, ScenarioConfig
from multiseek.rng import check_seed
from multiseek.views import BeliefView

#: rules of controller parameters (``Controller.check_parameters``)
POSITIVE_INTEGER = NumberRule(integer=True, above=0)
POSITIVE = NumberRule(above=0)
NON_NEGATIVE = NumberRule(minimum=0)
#: a fraction in ``(0, 1]`` and in ``[0, 1]``
FRACTION = NumberRule(above=0, maximum=1)
UNIT_INTERVAL = NumberRule(minimum=0, maximum=1)


class Controller(ABC):
    """Base class of seeker controllers. Subclasses set ``name`` and implement ``act``."""

    name: ClassVar[str] = "controller"
    #: action modes the controller can produce
    action_modes: ClassVar[tuple[str, ...]] = ("discrete", "continuous")

    def __init__(self, config: ScenarioConfig, seed: int | None = None) -> None:
        check_config(config)
        seed = check_seed(seed)
        if config.action_mode not in self.action_modes:
            raise ValueError(
                f"controller {self.name!r} supports action_mode {self.action_modes}, "
                f"got {config.action_mode!r}"
            )
        self.config = config
        self.rng = np.random.default_rng(seed)

    def check_parameters(self, rule: NumberRule, **values: float | None) -> None:
        """A ValueError ``"<controller> <parameter> must ..., got <value>"`` for the first of
        the constructor's ``values`` (parameter name to value) that breaks ``rule``."""
        for parameter, value in values.items():
            problem = rule.problem(value)
            if problem is not None:
                raise ValueError(f"{self.name} {parameter} must {problem}, got {value!r}")

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; ``seed`` re-seeds the controller's own randomness."""
        seed = check_seed(seed)
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    @abstractmethod
    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        """The action for the seeker ``view.seeker_index``."""

    def __call__(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        if view.seekers.shape[0] != self.config.n_seekers:
            raise ValueError(
                f"controller {self.name!r} was built for n_seekers={self.config.n_seekers}, "
                f"the env has {view.seekers.shape[0]}: build it with the env's config"
            )
        return self.act(observation, view)

    def velocity_action(self, u_fraction: Floats) -> Any:
        """A velocity ``[north, east]`` (fraction of full speed) as an action of the config's
        action mode: itself (norm clipped to 1) or the nearest of the 12 headings (hold when
        the velocity is under half speed)."""
        return velocity_to_action(u_fraction, self.config.action_mode)


def check_config(config: Any) -> None:
    """A ValueError unless ``config`` is a ``ScenarioConfig`` (naming what it is)."""
    if not isinstance(config, ScenarioConfig):
        raise ValueError(f"config must be a ScenarioConfig, got {config!r}")


def check_path(controller: str, setting: str, value: Any, optional: bool = False) -> None:
    """A ValueError ``"<controller> <setting> must be a file path ..., got <value>"`` unless
    ``value`` is a ``str`` or ``os.PathLike`` (or None with ``optional``)."""
    if isinstance(value, (str, os.PathLike)) or (value is None and optional):
        return
    raise ValueError(
        f"{controller} {setting} must be a file path (a str or Path"
        f"{', or None' if optional else ''}), got {value!r}"
    )


ControllerFactory = Callable[..., Controller]
_REGISTRY: dict[str, ControllerFactory] = {}
C = TypeVar("C", bound=type[Controller])


def register(name: str) -> Callable[[C], C]:
    """Class decorator: make the controller available as ``make(name, config)``."""

    def wrap(cls: C) -> C:
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return wrap


def register_factory(name: str, factory: ControllerFactory) -> None:
    """Register a factory ``factory(config, seed=None, **kwargs) -> Controller``."""
    _REGISTRY[name] = factory


def available() -> list[str]:
    """Names of the registered controllers."""
    _load_builtin()
    return sorted(_REGISTRY)


#: the name suffix of a shielded controller: ``make("mappo+shield", config)`` is ``mappo``
#: behind ``baselines.shield.Shield``
SHIELD_SUFFIX = "+shield"


def _model_file(name: str) -> tuple[str, str] | None:
    """``(NAME, PATH)`` of a name of the form ``NAME=PATH``; None for any other name."""
    if isinstance(name, str) and "=" in name:
        base, path = name.split("=", 1)
        return base, path
    return None


def name_problem(name: str) -> str | None:
    """Why ``make`` cannot build ``name`` (None: it can): an unknown controller, or a
    ``NAME=PATH`` whose ``NAME`` flies no model file or that gives no path."""
    _load_builtin()
    form = _model_file(name)
    if form is not None:
        base, path = form
        if not (is_known(base) and takes_setting(base, "path")):
            fliers = ", ".join(n for n in available() if takes_setting(n, "path"))
            return (
                f"controller {name!r}: NAME=PATH needs a learned controller NAME that flies a "
                f"model file (one of {fliers})"
            )
        return None if path else f"controller {name!r}: no model path after '='"
    if isinstance(name, str) and (
        name in _REGISTRY
        or (name.endswith(SHIELD_SUFFIX) and name[: -len(SHIELD_SUFFIX)] in _REGISTRY)
    ):
        return None
    return (
        f"unknown controller {name!r}; available: {', '.join(available())} "
        f"(and any of them with {SHIELD_SUFFIX!r})"
    )


def is_known(name: str) -> bool:
    """Whether ``make`` builds ``name``: a registered controller, or one with
    ``SHIELD_SUFFIX``, or ``NAME=PATH`` of a known ``NAME`` that flies a model file."""
    return name_problem(name) is None


def make(name: str, config: ScenarioConfig, seed: int | None = None, **kwargs: Any) -> Controller:
    """The controller ``name`` for ``config``; an unknown name is a ValueError. ``<name>+shield``
    is ``<name>`` behind a safety shield (``baselines.shield``; keywords ``shield_<setting>``
    go to the shield). ``NAME=PATH`` is the learned controller ``NAME`` flying the model file
    ``PATH`` (its ``path`` keyword: ``td3=runs/td3/td3.zip``, ``mappo=runs/team/team.pt``)."""
    problem = name_problem(name)
    if problem is not None:
        raise ValueError(problem)
    check_config(config)
    seed = check_seed(seed)
    form = _model_file(name)
    if form is not None:
        return make(form[0], config, seed=seed, path=form[1], **kwargs)
    if name not in _REGISTRY:  # "<name>+shield"
        from baselines.shield import shielded

        return shielded(name[: -len(SHIELD_SUFFIX)], config, seed=seed, **kwargs)
    factory = _REGISTRY[name]
    check_keywords(name, factory, kwargs)
    return factory(config, seed=seed, **kwargs)


def takes_setting(name: str, setting: str) -> bool:
    """Whether the registered controller ``name`` takes the keyword ``setting`` (a
    ``<name>+shield`` takes its controller's and ``shield_<setting>`` keywords)."""
    if not isinstance(name, str) or not is_known(name):
        return False
    form = _model_file(name)
    if form is not None:  # "NAME=PATH" takes NAME's settings
        return takes_setting(form[0], setting)
    if name not in _REGISTRY:
        from baselines.shield import Shield

        if setting.startswith("shield_"):
            return _takes(Shield, setting[len("shield_") :])
        return takes_setting(name[: -len(SHIELD_SUFFIX)], setting)
    return _takes(_REGISTRY[name], setting)


def _takes(factory: Callable[..., Any], setting: str) -> bool:
    names = _keywords(factory)
    return names is None or setting in names


def _keywords(factory: Callable[..., Any]) -> list[str] | None:
    """The keyword names ``factory`` takes, in order; None when it takes any (``**kwargs``)
    or has no signature to read."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return None
    return [k for k, p in params.items() if p.kind is not inspect.Parameter.VAR_POSITIONAL]


def check_keywords(
    name: str, factory: Callable[..., Any], kwargs: dict[str, Any], prefix: str = ""
) -> None:
    """A ValueError naming the keywords (``prefix`` + key, as the caller wrote them) that
    controller ``name``'s ``factory`` does not take, and those it does, before it is called."""
    taken = _keywords(factory)
    if taken is None:  # any keyword, or no signature to read: the call itself will tell
        return
    fixed = ("config", "seed", "controller", "inner")  # given by make and shielded
    unknown = sorted(set(kwargs) - set(taken))
    if unknown:
        accepted = ", ".join(prefix + k for k in taken if k not in fixed) or "none"
        raise ValueError(
            f"controller {name!r} takes no setting "
            f"{', '.join(repr(prefix + k) for k in unknown)}; its settings: {accepted}"
        )


def _load_builtin() -> None:
    import importlib

    builtin = ("simple", "greedy", "mpc", "learned", "rllib_seeker", "mappo")
    for module in (f"baselines.{name}" for name in builtin):
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as err:
            if err.name != module:
                raise
