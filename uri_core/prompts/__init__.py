"""The paper's prompt templates (appendix F), filled from a domain's simulator information.

Every prompt is one system message and one user message. The user message starts with a
`# Task: <role>` heading and carries its inputs in tagged sections (<text>...</text>), so that
both a real model and the offline simulator can read them. Templates are plain text files beside
this module, named after the role.

A state appears once in a prompt, as the game writes it (<observation>, Domain.state_text; the next state
in <next_observation>); an action as its index and meaning (<action>, Domain.action_text).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uri_core.domain import SimInfo

if TYPE_CHECKING:
    from uri_core.domain import Domain
    from uri_core.schemas import Segment

_DIR = Path(__file__).parent


@cache
def template(role: str) -> str:
    path = _DIR / f"{role}.txt"
    if not path.exists():
        raise KeyError(f"no prompt template for role {role!r}")
    return path.read_text(encoding="utf-8")


def section(tag: str, body: Any) -> str:
    text = body if isinstance(body, str) else json.dumps(body, ensure_ascii=False)
    return f"<{tag}>\n{text}\n</{tag}>"


def build(role: str, info: SimInfo, kind: str | None = None, **sections: Any) -> list[dict[str, str]]:
    """Messages for `role`; `sections` become tagged sections appended after the template."""
    fill = {
        "task_info": info.task_info,
        "observation_space_desc": info.observation_space_desc,
        "action_space_desc": info.action_space_desc,
        "scope_fields": info.scope_fields,
        "knowledge_type": kind or "",
        "knowledge_type_desc": info.knowledge_type.get(kind or "", ""),
        "knowledge_function_example": info.knowledge_function_example.get(kind or "", ""),
        "knowledge_format": info.knowledge_format.get(kind or "", ""),
        "code_vocabulary": info.code_vocabulary,
        "code_example": info.code_example.get(kind or "", ""),
        "next_state_keys": info.next_state_keys,
        "hint": info.hints.get(kind or role, ""),
        "inference_format_example": info.inference_format_example.get(kind or role, ""),
        # the dynamics_reward prompt asks for the reward beside the next state
        "reward_knowledge_format": info.knowledge_format.get("reward", ""),
        "reward_hint": info.hints.get("reward", ""),
    }
    body = template(role).format(**fill).rstrip()
    tagged = [section("knowledge_type", kind)] if kind else []
    tagged += [section(tag, value) for tag, value in sections.items() if value is not None]
    user = f"# Task: {role}\n\n{body}\n\n" + "\n\n".join(tagged)
    system = f"You are {info.task_info} You answer in pure JSON only."
    return [{"role": "system", "content": system}, {"role": "user", "content": user}]


def extract_messages(domain: Domain, kind: str, context: list[Segment]) -> list[dict[str, str]]:
    """The extract prompt: the newest paragraph in <text>, the ones before it still in the context in <context>."""
    earlier = "\n\n".join(s.text for s in context[:-1]) or None
    return build("extract", domain.sim_info, kind, context=earlier, text=context[-1].text)
