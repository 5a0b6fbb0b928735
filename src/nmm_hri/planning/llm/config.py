"""Planner backends by name, built from a config mapping (a TOML table or CLI options).

    [planner]
    backend = "local"            # "rules" | "local" | "openai"
    mode = "choose"              # "choose" | "intention" | "program"
    cache_dir = "out/llm-cache"  # optional reply cache
    [planner.local]
    model_path = "..."           # optional; default: the bundled SmolLM2-135M-Instruct
    [planner.openai]
    base_url = "http://127.0.0.1:8000/v1"   # or NMM_HRI_LLM_BASE_URL / OPENAI_BASE_URL
    model = "gpt-4o-mini"                   # or NMM_HRI_LLM_MODEL
    api_key_env = "OPENAI_API_KEY"          # the key is read from this variable
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import Any

from nmm_hri.errors import NmmHriError
from nmm_hri.planning.base import Planner
from nmm_hri.planning.llm.backends import LlamaCppBackend, LocalConfig, OpenAIBackend, OpenAIConfig
from nmm_hri.planning.llm.cache import ReplyCache
from nmm_hri.planning.llm.planner import LLMPlanner, LLMPlannerConfig
from nmm_hri.planning.rule_planner import RulePlanner


class PlannerConfigError(NmmHriError):
    """The planner config names an unknown backend or option."""


def _take(cls: type, raw: Mapping[str, Any], where: str) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = set(raw) - names
    if unknown:
        raise PlannerConfigError(f"{where}: unknown option(s) {', '.join(sorted(unknown))}; "
                                 f"options are: {', '.join(sorted(names))}")
    return cls(**raw)


def _llm_options(raw: Mapping[str, Any]) -> tuple[LLMPlannerConfig, ReplyCache | None]:
    opts = {k: v for k, v in raw.items() if k not in ("backend", "local", "openai", "cache_dir")}
    config = _take(LLMPlannerConfig, opts, "planner")
    cache_dir = raw.get("cache_dir")
    return config, ReplyCache(cache_dir) if cache_dir else None


def _rules(raw: Mapping[str, Any]) -> Planner:
    return RulePlanner()


def _local(raw: Mapping[str, Any]) -> Planner:
    config, cache = _llm_options(raw)
    backend = LlamaCppBackend(_take(LocalConfig, raw.get("local", {}), "planner.local"))
    return LLMPlanner(backend, config, cache=cache)


def _openai(raw: Mapping[str, Any]) -> Planner:
    config, cache = _llm_options(raw)
    section = dict(raw.get("openai", {}))
    key_env = section.pop("api_key_env", None)
    if key_env:
        section["api_key"] = os.environ.get(str(key_env))
    backend = OpenAIBackend(_take(OpenAIConfig, section, "planner.openai"))
    return LLMPlanner(backend, config, cache=cache)


PLANNERS: dict[str, Callable[[Mapping[str, Any]], Planner]] = {
    "rules": _rules,
    "local": _local,
    "openai": _openai,
}


def make_planner(config: Mapping[str, Any] | str = "rules") -> Planner:
    """A planner from a backend name or a config mapping ({"backend": ..., ...})."""
    raw: Mapping[str, Any] = {"backend": config} if isinstance(config, str) else config
    name = str(raw.get("backend", "rules"))
    factory = PLANNERS.get(name)
    if factory is None:
        raise PlannerConfigError(f"no planner backend {name!r}; backends are: "
                                 f"{', '.join(sorted(PLANNERS))}")
    return factory(raw)
