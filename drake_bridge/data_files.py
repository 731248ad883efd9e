"""Reading the YAML and JSON files users hand the product, under one set of bounds.

A scenario, a design file, a campaign matrix and a calibration file are all small; each is
read here, so that none can ask for gigabytes or a deep recursion whatever its format:
at most MAX_VALUES values once YAML aliases are expanded (counted on the node graph, in
linear time, before anything is expanded), at most MAX_DEPTH levels of nesting, and no key
given twice in one mapping (YAML and JSON parsers silently keep the last one). Every
refusal is the caller's error class (an InputError), one line that starts with
`what` (the file, or "scenario").
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from drake_bridge.errors import InputError

MAX_VALUES = 20000            # scalars and collections after alias expansion
MAX_DEPTH = 20                # nesting levels (the deepest schema, the scenario's, has 5)


def read_text(path, what: str, error=InputError, *, max_bytes: int, size: str,
              typical: str) -> str:
    """The text of a small input file: UTF-8 without NUL bytes, at most `max_bytes` (read no
    further, so a device file or a fifo cannot hand over gigabytes); `error` naming `what`
    otherwise ("is a folder", "cannot read", "is larger than `size` (`typical`)")."""
    path = Path(path)
    try:
        if path.is_dir():
            raise error(f"{what} is a folder")
        with open(path, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as e:
        raise error(f"cannot read {what}: {e.strerror or e}") from None
    if len(raw) > max_bytes:
        raise error(f"{what} is larger than {size} ({typical})")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"{what} is not UTF-8 text (byte {e.start})") from None
    if "\x00" in text:
        raise error(f"{what} is not text (it holds NUL bytes)")
    return text


def _node_size(node, error, what: str, depth: int = 0, memo=None) -> int:
    """How many values the YAML node graph holds once its aliases are expanded (an alias is
    the same node object again, so this counts in linear time what expansion would make);
    refuses nesting deeper than MAX_DEPTH and a mapping with a key given twice."""
    memo = {} if memo is None else memo
    if id(node) in memo:
        return memo[id(node)]
    if depth > MAX_DEPTH:
        raise error(f"{what} is nested more than {MAX_DEPTH} levels deep")
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(_node_size(n, error, what, depth + 1, memo) for n in node.value)
    elif isinstance(node, yaml.MappingNode):
        seen = set()
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.tag != "tag:yaml.org,2002:merge":
                if k.value in seen:
                    raise error(f"{what}: key {k.value[:40]!r} is given twice in one mapping "
                                f"(line {k.start_mark.line + 1}); give each key once")
                seen.add(k.value)
            size += _node_size(k, error, what, depth + 1, memo) + \
                _node_size(v, error, what, depth + 1, memo)
    size = min(size, MAX_VALUES + 1)
    memo[id(node)] = size
    return size


def load_yaml(text: str, what: str, error=InputError, loader_class=yaml.SafeLoader):
    """The data of one YAML document, within the bounds (`error` naming `what` if not)."""
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is not None and _node_size(node, error, what) > MAX_VALUES:
            raise error(f"{what} expands to more than {MAX_VALUES} values (YAML aliases or "
                        "long lists); such a file holds a few hundred")
        return loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as e:
        raise error(f"{what} is not valid YAML: " + " ".join(str(e).split())[:200]) from None
    except RecursionError:
        raise error(f"{what} is nested more than {MAX_DEPTH} levels deep") from None
    finally:
        loader.dispose()


def load_json(text: str | bytes, what: str, error=InputError):
    """The data of a JSON text, within the bounds; NaN and Infinity are not JSON."""
    def pairs(items):
        out = {}
        for k, v in items:
            if k in out:
                raise error(f"{what}: key {k[:40]!r} is given twice in one object; give each "
                            "key once")
            out[k] = v
        return out

    def constant(name):
        raise error(f"{what}: {name} is not a JSON number")

    try:
        data = json.loads(text, object_pairs_hook=pairs, parse_constant=constant)
    except RecursionError:
        raise error(f"{what} is nested more than {MAX_DEPTH} levels deep") from None
    except UnicodeDecodeError as e:
        raise error(f"{what} is not UTF-8 text (byte {e.start})") from None
    except ValueError as e:   # the parser's (ours are no ValueError)
        raise error(f"{what}: not valid JSON ({str(e).splitlines()[0][:100]})") from None
    _check_depth(data, error, what)
    return data


def _check_depth(data, error, what: str) -> None:
    """Refuse nesting deeper than MAX_DEPTH (walked without recursion)."""
    stack = [(data, 0)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise error(f"{what} is nested more than {MAX_DEPTH} levels deep")
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)
