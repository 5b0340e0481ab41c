"""The registry of the plugin's methods: every policy type with what the rest of the package needs to
know about it (its config class, the model card's summary and citation, the option sets the test suite
builds it with).

A method registers itself from its sub-package's ``__init__`` (``lerobot_primenet/policies/<type>/``);
the model card, the test parametrisation and the train-speed benchmark read this registry, so adding a
method is one sub-package plus one import in :mod:`lerobot_primenet.policies`. This module imports no
method: it sits below all of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import PreTrainedConfig


@dataclass(frozen=True)
class MethodInfo:
    """One policy type of the plugin."""

    # the name registered with LeRobot (``--policy.type``); the config class must be registered under it
    policy_type: str
    # the config class (``PreTrainedConfig`` subclass); its sibling ``modeling_*`` / ``processor_*``
    # modules hold the policy class and the processor factory, by LeRobot's naming convention
    config_class: type
    # one markdown paragraph for the model card: what the method does, after which paper
    summary: str
    # BibTeX of the method's paper
    citation: str
    # option sets (``--policy.<key>=<value>``) the test suite trains the method with; ``{}`` = defaults
    variants: tuple[dict, ...] = field(default=({},))

    def __post_init__(self) -> None:
        known = PreTrainedConfig.get_known_choices()
        if known.get(self.policy_type) is not self.config_class:
            raise ValueError(
                f"{self.config_class.__name__} is not LeRobot's policy type {self.policy_type!r}: decorate it "
                f"with @PreTrainedConfig.register_subclass({self.policy_type!r})."
            )


METHODS: dict[str, MethodInfo] = {}


def register_method(method: MethodInfo) -> MethodInfo:
    """Add ``method`` to :data:`METHODS`; a second, different method under the same type is an error."""
    known = METHODS.get(method.policy_type)
    if known is not None and known != method:
        raise ValueError(f"A method is already registered as {method.policy_type!r}: {known.config_class}.")
    METHODS[method.policy_type] = method
    return method


def get_method(policy_type: str) -> MethodInfo:
    """The registered method of ``policy_type``, with the known types in the error otherwise."""
    try:
        return METHODS[policy_type]
    except KeyError:
        raise KeyError(
            f"No method of the plugin is registered as {policy_type!r}; known: {sorted(METHODS)}."
        ) from None


def method_variants() -> list[tuple[str, dict]]:
    """(policy type, options) for every registered method and every option set it declares: what the
    test suite parametrises over."""
    return [(policy_type, options) for policy_type, method in METHODS.items() for options in method.variants]
