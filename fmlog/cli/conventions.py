"""The command line's conventions, in one place: help format, deprecated spellings, `--json`.

- Help shows every flag's default (argparse's ArgumentDefaultsHelpFormatter), keeps the
  description's and epilog's line breaks (examples), and every flag has a help text.
- One naming scheme: the thing a command works on is positional (`fmlog plan PROBLEM`, `fmlog eval
  DATA`), outputs are `--out`, a count of seeds is `--num-seeds` (`--seed` is a random seed), one
  iteration budget is `--iters`, a list of budgets `--budgets`, initializers `--init` (one, or a
  comma list where a command compares several), `--workers` defaults to 1.
- Old spellings stay for one release as hidden aliases that print a deprecation warning on stderr.
"""

from __future__ import annotations

import argparse
import sys


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults appended to each flag's help (ArgumentDefaultsHelpFormatter, except where there is none
    to show: None, a switch's False, or a help text that states its own default); description and
    epilog printed as written."""

    def _get_help_string(self, action):
        text = action.help or ""
        if any(action.default is v for v in (None, False, argparse.SUPPRESS)) or "default" in text:
            return text
        return super()._get_help_string(action)


class _DeprecatedAlias(argparse.Action):
    """An old spelling: warns, then stores into `dest` (the new flag's, or a positional's holder)."""

    def __init__(self, option_strings, dest, new: str = "", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{parser.prog}: warning: {option_string} is deprecated and will be removed; use {self.new}",
              file=sys.stderr)
        setattr(namespace, self.dest, True if self.nargs == 0 else values)


def deprecated_alias(parser: argparse.ArgumentParser, old: str, dest: str, new: str, **kwargs) -> None:
    """Accept `old` as a hidden, warning spelling of the flag `new` (whose argparse dest is `dest`)."""
    parser.add_argument(old, dest=dest, action=_DeprecatedAlias, new=new, help=argparse.SUPPRESS,
                        default=argparse.SUPPRESS, **kwargs)


def positional_with_alias(parser: argparse.ArgumentParser, dest: str, old: str, metavar: str, help: str,
                          required: bool = True, **kwargs) -> None:
    """A positional `dest` (required unless required=False) that the old flag `old` may still give
    (deprecated): both are optional to argparse, and `resolve_aliases` after parsing says what is
    missing or doubled."""
    parser.add_argument(dest, nargs="?", metavar=metavar, help=help, default=None, **kwargs)
    holder = f"_alias_{dest}"
    parser.add_argument(old, dest=holder, action=_DeprecatedAlias, new=f"the positional {metavar}",
                        help=argparse.SUPPRESS, default=None, **kwargs)
    aliases = parser.get_default("_positional_aliases") or ()
    parser.set_defaults(_positional_aliases=(*aliases, (dest, holder, old, metavar, required)))


def resolve_aliases(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Move each old flag's value to its positional; exit 2 (argparse's error) if neither or both were given."""
    for dest, holder, old, metavar, required in getattr(args, "_positional_aliases", ()) or ():
        new, legacy = getattr(args, dest, None), getattr(args, holder, None)
        if new is not None and legacy is not None:
            parser.error(f"{metavar} given twice (positional and {old}); give it once, as the positional")
        if new is None and legacy is None and required:
            parser.error(f"the following arguments are required: {metavar}")
        setattr(args, dest, new if new is not None else legacy)


def add_json(parser: argparse.ArgumentParser, what: str = "the result") -> None:
    parser.add_argument("--json", action="store_true", help=f"print {what} as one JSON document on stdout, nothing else")
