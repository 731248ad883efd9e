"""Loading a scenario: the YAML walked against the schema first (an error names the field),
then read by Drake's typed loader, then checked (checks.py)."""

from __future__ import annotations

import dataclasses
import re
import typing
from pathlib import Path
from typing import Any

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_bridge.data_files import load_yaml, read_text
from drake_bridge.errors import ScenarioError, excerpt
from drake_bridge.paths import default_scenario_file
from drake_bridge.scenario.checks import validate
from drake_bridge.scenario.schema import CONTACT_MODELS, Physics, Scenario

# A small file must not expand into gigabytes (YAML aliases, a device file, deep nesting:
# data_files.py bounds those).
MAX_FILE_BYTES = 1 << 20      # 1 MiB: the default scenario is 2 KB
# YAML 1.2 floats such as 1e-3 (PyYAML's 1.1 resolver reads them as strings; Drake's
# loader and every other YAML 1.2 reader take them as numbers).
_FLOAT_RE = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")


class _Tagged:
    def __init__(self, tag: str, value: object):
        self.tag, self.value = tag, value


class _TagKeepingLoader(yaml.SafeLoader):  # type: ignore[misc]  # PyYAML is untyped
    pass


def _construct_tagged(loader: yaml.SafeLoader, tag_suffix: str, node: yaml.Node) -> _Tagged:
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged(tag_suffix, value)


_TagKeepingLoader.add_multi_constructor("!", _construct_tagged)


def _type_name(tp: object) -> str:
    return getattr(tp, "__name__", str(tp))


def _check(tp: Any, value: object, path: str) -> None:
    """Raise ScenarioError if `value` (plain YAML data) does not fit type `tp`."""
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(options) < len(typing.get_args(tp)):
            return
        if len(options) == 1:   # Optional[X]
            _check(options[0], value, path)
            return
        if all(dataclasses.is_dataclass(a) for a in options):
            names = {a.__name__: a for a in options}
            if isinstance(value, dict):
                # Untagged: the first alternative, as Drake's yaml_load_typed reads it (and
                # yaml_dump_typed writes it: the effective scenario beside a report).
                _check(options[0], value, path)
                return
            if not isinstance(value, _Tagged) or value.tag not in names:
                raise ScenarioError(f"scenario field '{path}' must be tagged with one of "
                                    + ", ".join(f"!{n}" for n in names))
            _check(names[value.tag], value.value, path)
            return
        raise ScenarioError(f"scenario field '{path}': unsupported union")
    if isinstance(value, _Tagged):
        raise ScenarioError(f"scenario field '{path}' takes no tag (got !{value.tag})")
    if dataclasses.is_dataclass(tp) or hasattr(tp, "__fields__"):
        if not isinstance(value, dict):
            raise ScenarioError(f"scenario field '{path or '<top>'}' must be a mapping "
                                f"of {_type_name(tp)} fields")
        # A dataclass of ours, or one of Drake's config structs (MultibodyPlantConfig).
        hints = typing.get_type_hints(tp) if dataclasses.is_dataclass(tp) else \
            {f.name: f.type for f in tp.__fields__}
        for key, item in value.items():
            sub = f"{path}.{key}" if path else str(key)
            if key not in hints:
                name = str(key) if len(str(key)) <= 40 else str(key)[:35] + " ..."
                sub = f"{path}.{name}" if path else name
                hint = ("; the scenario has one seed, 'random_seed', at the top"
                        if key == "seed" else "")
                raise ScenarioError(f"scenario field '{sub}' is unknown; {_type_name(tp)} "
                                    f"has: {', '.join(hints)}{hint}")
            _check(hints[key], item, sub)
        return
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"scenario field '{path}' must be a list")
        (item_type,) = typing.get_args(tp)
        for i, item in enumerate(value):
            _check(item_type, item, f"{path}[{i}]")
        return
    if tp is float:
        if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"scenario field '{path}' must be a number, got "
                                f"{excerpt(value)}")
        return
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"scenario field '{path}' must be true or false, got "
                                f"{excerpt(value)}")
        return
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"scenario field '{path}' must be an integer, got "
                                f"{excerpt(value)}")
        return
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"scenario field '{path}' must be a string, got "
                                f"{excerpt(value)}")
        return
    raise ScenarioError(f"scenario field '{path}': unsupported type {tp}")


def load_scenario_text(text: str) -> Scenario:
    """Parse and check a scenario from YAML text."""
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(f"scenario text is {len(text)} characters; at most "
                            f"{MAX_FILE_BYTES} are read")
    data = load_yaml(text, "scenario", ScenarioError, _TagKeepingLoader)
    if data is None:
        data = {}
    _check(Scenario, data, "")
    physics: dict[str, Any] = data["physics"] if isinstance(data.get("physics"), dict) else {}
    plant: dict[str, Any] = physics["plant"] if isinstance(physics.get("plant"), dict) else {}
    contact = physics.get("contact", Physics().contact)
    if "contact_model" in plant and plant["contact_model"] != CONTACT_MODELS.get(contact):
        raise ScenarioError("scenario field 'physics.plant.contact_model' follows "
                            "'physics.contact' (corner_spheres: point, hydroelastic: "
                            "hydroelastic_with_fallback); set physics.contact instead")
    scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario()) if data \
        else Scenario()
    validate(scenario)
    return scenario


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario file (default: the shipped models/scenarios/default.yaml); at most
    MAX_FILE_BYTES, UTF-8 text."""
    path = Path(path) if path is not None else Path(default_scenario_file())
    text = read_text(path, f"scenario file {path}", ScenarioError, max_bytes=MAX_FILE_BYTES,
                     size=f"{MAX_FILE_BYTES // 1024} KiB", typical="a scenario is a few KB of YAML")
    return load_scenario_text(text)

