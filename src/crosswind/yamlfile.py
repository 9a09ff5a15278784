"""YAML as the operator's files need it: safe loading that refuses a key given twice.

PyYAML's safe_load keeps the last of two equal keys without a word, so a landing file with
`max_attempts: 3` and, further down, `max_attempts: 5` flies 5 while its author reads 3.
The loader here raises a yaml.MarkedYAMLError instead, with the line of the second key,
which every caller already reports with the file's name.
"""

from __future__ import annotations

from typing import Any

import yaml

__all__ = ["safe_load_strict"]


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader whose mappings refuse duplicate keys (merge keys `<<` keep their meaning)."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    seen: dict[Any, yaml.Node] = {}
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # `<<: *anchor`: its keys may be overridden, that is what it is for
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            continue  # construct_mapping below reports the unhashable key
        if key in seen:
            raise yaml.constructor.ConstructorError(
                "while reading a mapping", node.start_mark,
                f"found the key {key!r} a second time (first on line "
                f"{seen[key].start_mark.line + 1}); give each key once", key_node.start_mark)
        seen[key] = key_node
    loader.flatten_mapping(node)
    return loader.construct_mapping(node, deep=True)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def safe_load_strict(text: str) -> Any:
    """yaml.safe_load, except that a mapping with a key given twice is a YAML error."""
    return yaml.load(text, Loader=_StrictLoader)
