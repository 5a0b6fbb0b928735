"""The language-model planner: local (llama.cpp) and OpenAI-compatible backends.

The model never names a skill or object that is not there (schemas built per request),
never overrides pointing (cross-check), and never executes anything (every answer is parsed
into typed data and verified afterwards). Optional dependencies: ``pip install 'nmm-hri[llm]'``.
"""

from nmm_hri.planning.llm.backends import (
    Backend,
    BackendError,
    LlamaCppBackend,
    LocalConfig,
    OpenAIBackend,
    OpenAIConfig,
    bundled_model_path,
)
from nmm_hri.planning.llm.cache import ReplyCache
from nmm_hri.planning.llm.candidates import Pointed, build_candidates, pointed_from_sequence
from nmm_hri.planning.llm.config import PLANNERS, PlannerConfigError, make_planner
from nmm_hri.planning.llm.parse import ReplyError
from nmm_hri.planning.llm.planner import LLMPlanner, LLMPlannerConfig
from nmm_hri.planning.llm.prompt import PlanRequest, assemble_messages, load_prompt_data

__all__ = [
    "PLANNERS",
    "Backend",
    "BackendError",
    "LLMPlanner",
    "LLMPlannerConfig",
    "LlamaCppBackend",
    "LocalConfig",
    "OpenAIBackend",
    "OpenAIConfig",
    "PlanRequest",
    "PlannerConfigError",
    "Pointed",
    "ReplyCache",
    "ReplyError",
    "assemble_messages",
    "build_candidates",
    "bundled_model_path",
    "load_prompt_data",
    "make_planner",
    "pointed_from_sequence",
]
