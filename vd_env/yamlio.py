"""Reading the project's YAML files safely: bounded, strict, with short messages.

Every loader (scenarios, tasks, physics parameters, training configs) reads its file with
:func:`read_yaml`, which refuses, with one short message naming the file:

* a file larger than :data:`MAX_BYTES`, or one that is not UTF-8 text (binary, UTF-16);
* a document of more than :data:`MAX_NODES` values *after alias expansion* (an "alias
  bomb" of nested ``&a [*b, *b, ...]`` is refused from its events, before anything is
  built), or nested deeper than :data:`MAX_DEPTH`;
* a mapping with a repeated key (YAML's "the last one wins" hides typos);
* anything PyYAML cannot parse (its message, shortened).

:func:`brief` is the one way an error message shows a user's value: never more than a
few dozen characters, whatever the value's size.
"""

from __future__ import annotations

import os
import reprlib
import stat
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

#: Largest config file accepted (bytes); the shipped ones are about 1 KB.
MAX_BYTES = 256 * 1024
#: Most values (scalars, lists and mappings, aliases expanded) in one document.
MAX_NODES = 20_000
#: Deepest nesting of lists and mappings.
MAX_DEPTH = 32
#: Longest error message (characters) a loader produces.
MAX_MESSAGE = 400

if TYPE_CHECKING:  # one base class for the checker; at run time libyaml's C loader when PyYAML has it
    _Base = yaml.SafeLoader
else:
    _Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MERGE = "tag:yaml.org,2002:merge"

_repr = reprlib.Repr()
_repr.maxstring = 40
_repr.maxother = 40
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 4
_repr.maxlevel = 2


def brief(value: Any) -> str:
    """A short ``repr`` of ``value`` for an error message (bounded, whatever its size)."""
    try:
        text = _repr.repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails is still named by its type
        return f"<{type(value).__name__}>"
    return text if len(text) <= 80 else text[:77] + "..."


def key_name(key: Any) -> str:
    """A mapping key as it reads in a field path (``timing.max_cycles``), shortened if long."""
    text = str(key)
    return text if len(text) <= 60 and text.isprintable() else brief(key)


def shorten(message: str, limit: int = MAX_MESSAGE) -> str:
    """``message`` cut to ``limit`` characters (with an ellipsis)."""
    message = str(message)
    return message if len(message) <= limit else message[: limit - 3] + "..."


class _StrictLoader(_Base):
    """PyYAML's safe loader (libyaml when available) that refuses repeated keys."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == _MERGE:
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    repeated = key in seen
                except TypeError:  # unhashable: SafeConstructor reports it
                    break
                if repeated:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"repeated key {brief(key)} (each key may appear once)", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _check_events(text: str) -> str | None:
    """Why ``text``'s YAML is too big or too deep once aliases are expanded, or None.

    Walks the parser's flat event stream (no recursion, nothing built), keeping the
    expanded size of every anchored node, and stops at the first limit passed."""
    anchors: dict[str | None, int] = {}  # an alias always names an anchor; None never looked up
    stack: list[list] = []  # [anchor, expanded size so far] per open collection
    total = 0
    for event in yaml.parse(text, Loader=_Base):
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            stack.append([event.anchor, 1])
            if len(stack) > MAX_DEPTH:
                return f"nested more than {MAX_DEPTH} levels deep"
            total += 1
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            anchor, size = stack.pop()
            if anchor is not None:
                anchors[anchor] = size
            if stack:
                stack[-1][1] += size
        elif isinstance(event, (yaml.ScalarEvent, yaml.AliasEvent)):
            if isinstance(event, yaml.AliasEvent):
                if any(entry[0] == event.anchor for entry in stack):
                    return f"the alias *{brief(event.anchor)} refers to a list or mapping that contains it"
                size = anchors.get(event.anchor, 1)
            else:
                size = 1
                if event.anchor is not None:
                    anchors[event.anchor] = 1
            total += size
            if stack:
                stack[-1][1] += size
        else:
            continue
        if total > MAX_NODES:
            return f"more than {MAX_NODES} values once aliases are expanded (a config is a few hundred)"
    return None


def _path_name(path: Path) -> str:
    text = str(path)
    return text if len(text) <= 300 and text.isprintable() else brief(text)


def regular_file(path: str | Path, error: type[Exception] = ValueError) -> Path:
    """``path`` if it names a regular file (following links); a FIFO, socket, device or
    folder is refused before anything opens it (opening a FIFO blocks until a writer comes)."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError) as exc:  # ValueError: a NUL character in the name
        raise error(f"{_path_name(path)}: cannot read the file ({getattr(exc, 'strerror', None) or exc})") from None
    if not stat.S_ISREG(mode):
        kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO (named pipe)" if stat.S_ISFIFO(mode)
                else "a socket" if stat.S_ISSOCK(mode) else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                else "not a regular file")
        raise error(f"{_path_name(path)}: is {kind}; give a regular file")
    return path


def read_text(path: str | Path, error: type[Exception] = ValueError) -> str:
    """The UTF-8 text of ``path`` (a regular file of at most :data:`MAX_BYTES`), or ``error``
    naming the file."""
    path = regular_file(path, error)
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise error(f"{_path_name(path)}: cannot read the file ({exc.strerror or exc})") from None
    except ValueError as exc:  # e.g. a NUL character in the name
        raise error(f"{_path_name(path)}: not a file name ({exc})") from None
    if len(data) > MAX_BYTES:
        raise error(f"{path}: the file is larger than {MAX_BYTES // 1024} KB; a config file is a few KB")
    if b"\x00" in data:
        raise error(f"{path}: not a text file (it contains NUL bytes; UTF-16 and binary files are refused, "
                    f"save it as UTF-8)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x}); save it as UTF-8") from None


def parse_yaml(text: str, source: str, error: type[Exception] = ValueError) -> Any:
    """The YAML document ``text`` as Python values, with the limits of this module."""
    try:
        why = _check_events(text)
        if why is not None:
            raise error(f"{source}: refused: {why}")
        return yaml.load(text, Loader=_StrictLoader)  # a safe loader (SafeConstructor)
    except yaml.YAMLError as exc:
        detail = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())  # one line
        raise error(shorten(f"{source}: not valid YAML: {detail}")) from None
    except (RecursionError, MemoryError, OverflowError) as exc:  # pragma: no cover - the limits come first
        raise error(f"{source}: refused: too large or too deep to read ({type(exc).__name__})") from None


def read_yaml(path: str | Path, error: type[Exception] = ValueError) -> Any:
    """Read and parse the YAML file ``path`` with every limit of this module; every problem
    is an ``error`` whose message starts with the file's name."""
    return parse_yaml(read_text(path, error), str(path), error)
