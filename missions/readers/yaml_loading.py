"""YAML parsed with every limit a hostile upload needs checked as the parser's events arrive, before anything
is expanded or constructed: anchors and aliases (a few hundred bytes that become gigabytes), node count,
nesting depth, non-core tags, a second document and an oversize checkpoint list."""

from __future__ import annotations

from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    DocumentEndEvent,
    DocumentStartEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
    StreamStartEvent,
)

from missions.model import MAX_CHECKPOINTS, MissionError
from missions.readers.common import MAX_NESTING, short_repr, too_many_checkpoints

#: most YAML nodes accepted: a valid mission has at most 500 checkpoints x 15 nodes (every checkpoint key
#: used) + 17 ≈ 7,500, and the cap keeps a file of millions of tiny nodes to a fraction of a second
YAML_MAX_NODES = 20_000
#: explicit tags a mission may use: the core scalars and collections; the rest (binary, timestamp, set,
#: python/..., local tags) are never a mission value
_YAML_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")}
#: the node each start event becomes
_YAML_NODE_FOR = {
    ScalarEvent: yaml.ScalarNode,
    SequenceStartEvent: yaml.SequenceNode,
    MappingStartEvent: yaml.MappingNode,
}


def _loader_class() -> type:
    """The parser: :data:`missions.readers._YAML_LOADER`, looked up on each read so that one name, where it has
    always been, switches the parser for every reader (the tests run every limit on both parsers)."""
    from missions import readers

    return readers._YAML_LOADER


def load_yaml(text: str, source: str) -> tuple[Any, yaml.Node | None]:
    """Parse ``text`` once into (data, root node), refusing what no mission needs before it costs anything.

    The parser (libyaml where PyYAML has it) only emits events; the nodes are composed here, not by
    ``yaml.compose``, so that each limit is checked on each event as it arrives: anchors/aliases (the way a
    few hundred bytes become gigabytes: the alias graph is small, but anything walking it as a tree is not),
    more than YAML_MAX_NODES nodes, nesting deeper than MAX_NESTING, non-core tags, a second document and
    more than MAX_CHECKPOINTS checkpoints. The Python data is then constructed from those nodes.
    """
    loader = _loader_class()(text)
    try:
        root = _compose_yaml(loader, source)
        if root is None:  # only comments
            return None, None
        try:
            return loader.construct_document(root), root
        except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as exc:
            # PyYAML's constructors raise plain errors for a scalar that matches a resolver but is no value,
            # e.g. the timestamp 2024-13-45 or "!!int abc"
            bad = _bad_yaml_scalar(loader, root)
            line = bad.start_mark.line + 1 if bad is not None else None
            what = short_repr(bad.value) if bad is not None else "a value"
            raise MissionError(source, f"not valid YAML: {what} cannot be read ({exc})", line) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise MissionError(
            source, f"not valid YAML: {getattr(exc, 'problem', exc)}", mark.line + 1 if mark else None
        ) from None
    finally:
        loader.dispose()


def _compose_yaml(loader: Any, source: str) -> yaml.Node | None:
    """The single document's node graph, built from ``loader``'s events with every limit checked per event."""
    root: yaml.Node | None = None
    open_nodes: list[yaml.Node] = []  # collections being filled; a mapping holds key, value, ... until it closes
    checkpoints: yaml.Node | None = None  # the root mapping's "checkpoints" sequence, counted as it fills
    nodes = documents = 0
    while True:
        event = loader.get_event()
        kind = type(event)
        if kind is StreamEndEvent:
            return root
        if kind is StreamStartEvent or kind is DocumentEndEvent:
            continue
        line = event.start_mark.line + 1
        if kind is DocumentStartEvent:
            documents += 1
            if documents > 1:
                raise MissionError(source, "a mission file holds one YAML document, found a second", line)
            continue
        if kind is SequenceEndEvent or kind is MappingEndEvent:
            node = open_nodes.pop()
            node.end_mark = event.end_mark
            if kind is MappingEndEvent:
                node.value = list(zip(node.value[::2], node.value[1::2], strict=True))
            continue
        if kind is AliasEvent or event.anchor is not None:
            sigil = "*" if kind is AliasEvent else "&"
            raise MissionError(
                source,
                f"YAML aliases/anchors are not allowed in mission files (found {sigil}{event.anchor[:40]})",
                line,
            )
        nodes += 1
        if nodes > YAML_MAX_NODES:
            raise MissionError(
                source, f"too many YAML nodes (at most {YAML_MAX_NODES}; a mission needs under 8,000)", line
            )
        cls = _YAML_NODE_FOR[kind]
        tag = event.tag
        if tag is None or tag == "!":
            tag = loader.resolve(cls, event.value if cls is yaml.ScalarNode else None, event.implicit)
        elif tag not in _YAML_TAGS:
            shown = tag.replace("tag:yaml.org,2002:", "!!")
            raise MissionError(source, f"YAML tag {short_repr(shown)} is not allowed in mission files", line)
        if cls is yaml.ScalarNode:
            node = yaml.ScalarNode(tag, event.value, event.start_mark, event.end_mark, style=event.style)
        elif len(open_nodes) >= MAX_NESTING:
            raise MissionError(source, f"YAML nested too deeply (at most {MAX_NESTING} levels)", line)
        else:
            node = cls(tag, [], event.start_mark, None, flow_style=event.flow_style)
        if open_nodes:
            parent = open_nodes[-1]
            parent.value.append(node)
            if parent is checkpoints and len(parent.value) > MAX_CHECKPOINTS:
                raise too_many_checkpoints(source, line, "checkpoints")
            if (
                parent is root
                and cls is yaml.SequenceNode
                and isinstance(parent, yaml.MappingNode)
                and len(parent.value) % 2 == 0  # the node is a value; its key is just before it
                and parent.value[-2].value == "checkpoints"
            ):
                checkpoints = node
        else:
            root = node
        if cls is not yaml.ScalarNode:
            open_nodes.append(node)


def _bad_yaml_scalar(loader: Any, root: yaml.Node) -> yaml.Node | None:
    """The first scalar the constructor cannot turn into a value (only called once construction failed)."""
    # the failed construction left its half-built nodes marked as in progress; start from a clean slate
    loader.constructed_objects, loader.recursive_objects = {}, {}
    todo = [root]
    while todo:
        node = todo.pop()
        if isinstance(node, yaml.ScalarNode):
            try:
                loader.construct_object(node)
            except (ValueError, TypeError, KeyError, AttributeError, OverflowError):
                return node
        elif isinstance(node, yaml.SequenceNode):
            todo.extend(reversed(node.value))
        else:
            todo.extend(n for pair in reversed(node.value) for n in reversed(pair))
    return None


def yaml_lines(root: yaml.Node | None) -> dict[tuple, int]:
    """Key path → 1-based line (of the key, for a mapping entry), so field errors can name their line.

    A walk with its own stack: the composer has bounded depth and size, and no aliases, so this is linear."""
    out: dict[tuple, int] = {}
    todo: list[tuple[tuple, yaml.Node]] = [((), root)] if root is not None else []
    while todo:
        path, node = todo.pop()
        out.setdefault(path, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = (*path, str(k.value))
                out[key] = k.start_mark.line + 1
                todo.append((key, v))
        elif isinstance(node, yaml.SequenceNode):
            todo.extend(((*path, i), v) for i, v in enumerate(node.value))
    return out
