"""The generated parts of the docs: tables whose one source is code.

Each block in a Markdown file sits between ``<!-- generated: NAME -->`` and
``<!-- end generated -->``; ``python scripts/update_docs.py`` rewrites them
and a test fails when a file and its source disagree.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Callable
from dataclasses import MISSING, fields
from types import MappingProxyType

from marv_mujoco.envs.observation import ObservationSpec
from marv_mujoco.envs.reward import TERMS, UAV_TERMS, RewardWeights, UavRewardWeights
from marv_mujoco.log import schema_markdown
from marv_mujoco.scenario.perception import PerceptionSpec
from marv_mujoco.status import EXIT_MEANINGS, MEANINGS


def _status_table() -> str:
    lines = ["| status | meaning |", "|---|---|"]
    lines += [f"| `{s.value}` | {m} |" for s, m in MEANINGS.items()]
    return "\n".join(lines) + "\n"


def _exit_table() -> str:
    lines = ["| exit status | meaning |", "|---|---|"]
    lines += [f"| {int(c)} | {m} |" for c, m in EXIT_MEANINGS.items()]
    return "\n".join(lines) + "\n"


def _observation_table() -> str:
    spec = ObservationSpec(n_trailers=2)
    lines = ["| block | entries (N = 2) | unit | meaning |", "|---|---|---|---|"]
    for f, sl in zip(spec.fields, spec.slices.values(), strict=True):
        lines.append(f"| `{f.name}` | {sl.start}..{sl.stop - 1} | {f.unit} | {f.meaning} |")
    return "\n".join(lines) + "\n"


def _reward_table(terms, weights) -> str:
    w = {f.name: getattr(weights, f.name) for f in fields(weights)}
    lines = ["| term | default weight | measure |", "|---|---|---|"]
    lines += [f"| `{k}` | {w[k]:g} | {m} |" for k, m in terms.items()]
    return "\n".join(lines) + "\n"


def attribute_docs(cls) -> dict[str, str]:
    """Each attribute's text in a class's Google-style ``Attributes:`` section, joined.

    Raises:
        KeyError: a dataclass field has no entry there.
    """
    doc = inspect.getdoc(cls) or ""
    section = doc.split("Attributes:", 1)[1] if "Attributes:" in doc else ""
    out: dict[str, str] = {}
    name = None
    for line in section.splitlines():
        m = re.match(r"^ {4}(\w+): (.*)$", line)
        if m:
            name, out[m.group(1)] = m.group(1), m.group(2)
        elif line.startswith(" " * 8) and name:
            out[name] += " " + line.strip()
        elif line.strip():
            break  # the section ends at the first line that is neither
    missing = [f.name for f in fields(cls) if f.name not in out]
    if missing:
        raise KeyError(f"{cls.__name__} documents no {', '.join(missing)}")
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "false" if not v else "true"
    if isinstance(v, str):
        return f'`"{v}"`'
    if isinstance(v, tuple):
        return "[" + ", ".join(_toml_value(c) for c in v) + "]"
    return repr(v)


def _perception_table() -> str:
    """The [perception] keys: each field of ``PerceptionSpec``, its default and its docstring."""
    doc = attribute_docs(PerceptionSpec)
    lines = ["| key | default | meaning |", "|---|---|---|"]
    for f in fields(PerceptionSpec):
        default = "" if f.default is MISSING else _toml_value(f.default)
        text = doc[f.name].replace("``", "`").replace("|", "/")  # reST literals, table cells
        lines.append(f"| `{f.name}` | {default} | {text} |")
    return "\n".join(lines) + "\n"


BLOCKS: MappingProxyType[str, Callable[[], str]] = MappingProxyType({
    "trajectory-schema": schema_markdown,
    "run-statuses": _status_table,
    "exit-codes": _exit_table,
    "env-observation": _observation_table,
    "env-reward": lambda: _reward_table(TERMS, RewardWeights()),
    "env-uav-reward": lambda: _reward_table(UAV_TERMS, UavRewardWeights()),
    "perception-keys": _perception_table,
})
_BLOCK = re.compile(r"(<!-- generated: ([\w-]+) -->\n)(.*?)(<!-- end generated -->)", re.S)


def render(text: str) -> str:
    """`text` with every generated block replaced by its source's current output.

    Raises:
        KeyError: a block names no known source.
    """
    return _BLOCK.sub(lambda m: m.group(1) + BLOCKS[m.group(2)]() + m.group(4), text)
