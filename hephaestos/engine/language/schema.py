"""JSON Schema of a rule base file, from the pydantic models of :mod:`~hephaestos.engine.language.spec`.

``hephaestos schema`` writes it to ``docs/rulebase.schema.json``; rule files
name it in a ``# yaml-language-server: $schema=...`` header so an editor
completes keys and checks types while the expert types. The names a
condition may read come from the one registry
(:mod:`~hephaestos.engine.language.names`) and are listed in the
description of ``when``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hephaestos.engine.language.ast import FUNCTIONS, QUANTIFIERS
from hephaestos.engine.language.names import LINE_NAMES, RELATION_NAMES, SCENE_NAMES
from hephaestos.engine.language.targets import BLOB_NAMES, EXPECTED_NAMES, EXPECTED_RELATION_NAMES, HYPOTHESIS_NAMES
from hephaestos.engine.language.spec import RuleBaseSpec

__all__ = ["rulebase_schema", "schema_text", "write_schema", "json_schema_text", "write_schema_text"]

def _when_description() -> str:
    return (
        "The condition, an expression (docs/rules.md), e.g. '20 <= length <= MAXLINELENGTH and straight'. "
        f"Line rules read: {', '.join(LINE_NAMES)}; inside {', '.join(q + '(...)' for q in QUANTIFIERS)} also "
        f"{', '.join(RELATION_NAMES)} and other.<line name>. Pair rules read {', '.join(RELATION_NAMES)}, "
        f"a.<line name>, b.<line name>. Rules for: expected read {', '.join(EXPECTED_RELATION_NAMES)}, "
        f"line.<line name> and expected.<name> ({', '.join(EXPECTED_NAMES)}); rules for: hypothesis read "
        f"{', '.join(HYPOTHESIS_NAMES)}, expected.<name> and blob.<name>; rules for: blob read {', '.join(BLOB_NAMES)}. "
        f"All read parameters and scene.<field> ({', '.join(SCENE_NAMES)}). "
        f"Functions: {', '.join(FUNCTIONS)}."
    )


def rulebase_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a rule base file, as a dict."""
    schema = RuleBaseSpec.model_json_schema(by_alias=True)
    schema["$defs"]["RuleSpec"]["properties"]["when"]["description"] = _when_description()
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def schema_text() -> str:
    """The schema as the text of ``docs/rulebase.schema.json`` (sorted keys, 2-space indent)."""
    return json_schema_text(rulebase_schema())


def write_schema(path: str | Path) -> Path:
    """Write the schema to ``path`` whole or not at all (temp file in the same folder, then replace)."""
    return write_schema_text(path, schema_text())


def json_schema_text(schema: dict[str, Any]) -> str:
    """A schema as the text of our ``docs/*.schema.json`` files (sorted keys, 2-space indent)."""
    return json.dumps(schema, indent=2, sort_keys=True) + "\n"


def write_schema_text(path: str | Path, text: str) -> Path:
    """Write a schema's text to ``path`` (its folder made if missing), whole or not at all."""
    from hephaestos.atomic import write_atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, text)
    return path
