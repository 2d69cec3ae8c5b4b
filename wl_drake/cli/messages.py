"""What the command line prints about itself: its name, and its errors, each one line.

argparse's own errors print the usage first, and a misspelt option of a command was reported by
the top-level parser (``wl-drake: error: unrecognized arguments: --contoller lpv``, after the
top-level usage), naming neither the command nor the option meant. :class:`OneLineParser` reports
every refusal as ``wl-drake <command>: error: <message>``, exit code 2; ``--help`` is argparse's.
"""

import argparse
import difflib
import sys

PROG = "wl-drake"
CLOSE_MATCH = 0.6
"""How alike a misspelt option and a command's option must be to be suggested (difflib's ratio)."""


def error(message: str) -> None:
    """``wl-drake: error: <message>`` on stderr, one line whatever the message holds, so scripts can grep it."""
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)


def _known(parser: argparse.ArgumentParser, word: str) -> bool:
    """False when ``word`` looks like an option that ``parser`` does not have (argparse's own test:
    exact, ``--opt=value``, a unique prefix; a negative number is a value). An ambiguous prefix is
    argparse's error."""
    found = parser._parse_optional(word)  # pylint: disable=protected-access
    if isinstance(found, list):  # Python >= 3.12.7 returns every match
        found = found[0] if found else None
    return found is None or found[0] is not None


def unrecognized(parser: argparse.ArgumentParser, words: list[str]) -> str:
    """The message for ``words`` that ``parser`` takes no option or argument for: each unknown option
    with the command's closest one when one is close (``--contoller (did you mean --controller?)``)."""
    flags = [w.split("=", 1)[0] for w in words if w.startswith("-") and w != "--" and not _known(parser, w)]
    if not flags:
        return f"unexpected argument{'s' if len(words) > 1 else ''} {' '.join(words)}"
    options = [o for action in parser._actions for o in action.option_strings if o.startswith("--")]
    said = []
    for flag in flags:
        close = difflib.get_close_matches(flag, options, n=1, cutoff=CLOSE_MATCH)
        said.append(f"{flag} (did you mean {close[0]}?)" if close else flag)
    return f"unrecognized argument{'s' if len(flags) > 1 else ''} {', '.join(said)}"


class OneLineParser(argparse.ArgumentParser):
    """argparse with every refusal one line, ``<prog>: error: <message>``, exit code 2 (the command's
    subparsers are of this class too: ``add_subparsers`` makes them so)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {' '.join(str(message).split())}\n")

    def _command(self, args: list[str]) -> tuple[int, argparse.ArgumentParser | None]:
        """Where in ``args`` the command is named (its first word that is not an option), and its parser."""
        actions = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
        at = next((i for i, w in enumerate(args) if not w.startswith("-")), len(args))
        return at, (actions[0].choices.get(args[at]) if actions and at < len(args) else None)

    def parse_args(self, args=None, namespace=None):
        """argparse's, except that an option the command does not have is reported first, by the
        command's parser (before argparse's check of the required options: ``run --contoller lpv``
        is about --contoller, not the missing --out), with the option meant."""
        args = sys.argv[1:] if args is None else list(args)
        at, command = self._command(args)
        words = args[at + 1 :]
        words = words[: words.index("--")] if "--" in words else words
        if command is not None and any(w.startswith("-") and not _known(command, w) for w in words):
            command.error(unrecognized(command, words))
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            owner = self if command is None or set(extras) & set(args[:at]) else command
            owner.error(unrecognized(owner, extras))
        return parsed


__all__ = ["CLOSE_MATCH", "OneLineParser", "PROG", "error", "unrecognized"]
