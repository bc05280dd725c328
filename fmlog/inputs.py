"""Reading what a user hands fmlog, bounded before it is read: files a size and a kind, JSON a depth,
a number range, one value per key and valid Unicode.

Every user file (problem JSON, trajectory .npy, a checkpoint's JSON, a run's config.json, a dataset's
dataset.json) is read through `read_file` (a regular file, at most `MAX_FILE_BYTES`: a FIFO, a
device or `/dev/zero` is refused before a byte is read) and JSON through `parse_json`. Each defect is
the caller's `FmlogError` subclass with a message that names the file and quotes at most 200
characters of the bad value (`fmlog.outputs.shown`).
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from pathlib import Path

from fmlog.errors import FmlogError
from fmlog.outputs import shown

MAX_FILE_BYTES = 16 * 1024 * 1024  # 16 MiB; a problem with 1,000 obstacles is ~250 KB, a paper checkpoint.json ~100 KB
MAX_JSON_DEPTH = 64  # nesting of arrays and objects (a problem file nests 4 deep)
MAX_JSON_INT = 2**63 - 1  # |integer| in a JSON file; beyond it no field of fmlog has a meaning
_SURROGATE_ESCAPE = re.compile(r"\\u[dD][89a-fA-F]")  # decoded UTF-8 holds no surrogate; only an escape makes one


def read_file(path, what: str, error: type[FmlogError], limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of regular file `path` (at most `limit`); `error` naming the file otherwise.
    what: the kind of file expected ("problem .json file"), for the messages."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))  # a FIFO opens without a writer
    except FileNotFoundError:
        raise error(f"{shown(path)}: no such file") from None
    except OSError as err:
        raise error(f"{shown(path)}: cannot read ({err.strerror or err})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{shown(path)}: is a folder; give a {what}")
        if not stat.S_ISREG(st.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if stat.S_ISCHR(st.st_mode) or
                    stat.S_ISBLK(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
            raise error(f"{shown(path)}: is {kind}, not a regular file; give a {what}")
        if st.st_size > limit:
            raise error(f"{shown(path)}: {st.st_size:,} bytes; a {what} is at most {limit:,} bytes")
        parts, left = [], limit + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            parts.append(chunk)
            left -= len(chunk)
    except OSError as err:
        raise error(f"{shown(path)}: cannot read ({err.strerror or err})") from None
    finally:
        os.close(fd)
    data = b"".join(parts)
    if len(data) > limit:  # it grew while being read
        raise error(f"{shown(path)}: more than {limit:,} bytes; a {what} is at most {limit:,} bytes")
    return data


def _number_checks(where: str, error: type[FmlogError]):
    def parse_int(text: str) -> int:
        digits = len(text.lstrip("-"))
        if digits > 19 or abs(int(text)) > MAX_JSON_INT:
            raise error(f"{where}: integer {shown(text, 40)} is out of range; "
                        f"integers are at most {MAX_JSON_INT:,} in magnitude")
        return int(text)

    def parse_float(text: str) -> float:
        value = float(text)
        if not math.isfinite(value):
            raise error(f"{where}: number {shown(text, 40)} is out of range (a finite double, |x| < 1.8e308)")
        return value

    def pairs(items: list) -> dict:
        out: dict = {}
        for key, value in items:
            if key in out:
                raise error(f"{where}: key {shown(json.dumps(key, ensure_ascii=False))} appears twice in one object; "
                            f"each key may appear once")
            out[key] = value
        return out

    return parse_int, parse_float, pairs


def _walk(value, where: str, error: type[FmlogError], strings: bool) -> None:
    """Depth <= MAX_JSON_DEPTH; with `strings`, every string (keys too) valid Unicode (a lone surrogate,
    which only a \\uD800-\\uDFFF escape can make, has no UTF-8)."""
    level, depth = [value], 1
    while level:
        nested = []
        for v in level:
            if type(v) is dict:
                if strings:
                    for k in v:
                        _check_text(k, where, error)
                nested.extend(v.values())
            elif type(v) is list:
                nested.extend(v)
            elif strings and type(v) is str:
                _check_text(v, where, error)
        level = [v for v in nested if type(v) in (dict, list) or (strings and type(v) is str)]
        if any(type(v) in (dict, list) for v in level):
            depth += 1
            if depth > MAX_JSON_DEPTH:
                raise error(f"{where}: nested deeper than {MAX_JSON_DEPTH} arrays/objects")


def _check_text(s: str, where: str, error: type[FmlogError]) -> None:
    try:
        s.encode("utf-8")
    except UnicodeEncodeError as err:
        raise error(f"{where}: string {shown(json.dumps(s), 60)} holds a lone surrogate "
                    f"({s[err.start]!r} at character {err.start}), which is not valid UTF-8 text") from None


def parse_json(data: bytes, where: str, error: type[FmlogError], what: str = "JSON file"):
    """Decode UTF-8 JSON, bounded: see the module docstring. `where` names the source in messages."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{where}: not UTF-8 text (byte {err.object[err.start:err.start + 1]!r} at offset {err.start}); "
                    f"a {what} is UTF-8 JSON") from None
    parse_int, parse_float, pairs = _number_checks(where, error)
    try:
        value = json.loads(text, object_pairs_hook=pairs, parse_int=parse_int, parse_float=parse_float)
    except json.JSONDecodeError as err:
        raise error(f"{where}: malformed JSON at line {err.lineno} column {err.colno}: {err.msg}") from None
    except RecursionError:
        raise error(f"{where}: nested deeper than {MAX_JSON_DEPTH} arrays/objects") from None
    _walk(value, where, error, strings=_SURROGATE_ESCAPE.search(text) is not None)
    return value


def read_json(path, what: str, error: type[FmlogError], limit: int = MAX_FILE_BYTES, where: str | None = None):
    """`parse_json(read_file(path))`; `where` (default: the path) names the file in messages."""
    return parse_json(read_file(path, what, error, limit), shown(where or path), error, what)
