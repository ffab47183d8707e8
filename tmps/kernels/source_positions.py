"""Taichi's source positions without its line wrapping: a shorter start for every run.

Why.  When Taichi 1.7 turns a kernel's Python into its IR (in every process: its offline cache
keeps the compiled code, not the transformed kernel), it formats a position message for every
AST node, "File ..., line N, in f:" plus the source line and a caret line under the node, and
passes each line through ``textwrap.TextWrapper(width=80).wrap``.  The messages are only read
when a kernel fails to compile or an assertion fires, but the wrapping alone is about a quarter
of the transform: the 2 mm dam break made 17,322 ``wrap`` calls before its second step.  Its
start (``initialise`` and two steps, offline cache warm) took 0.93-0.97 s with them and 0.86-0.88 s
without on an idle core, 2.23-2.36 s and 2.08-2.11 s with both cores busy
(``benchmarks/results/speed/FINDINGS_sixth_pass.md``).

What.  The ``TextWrapper`` that Taichi's ``ast_transformer_utils`` module uses is replaced by a
subclass whose ``wrap`` answers directly where the line fits the width and holds only printable
ASCII: then ``TextWrapper.wrap`` returns the line itself with its trailing blanks dropped, and an
empty list for a blank line, and so does this.  Any other line goes to ``TextWrapper.wrap``, so
the messages are the same text in every case (``tests/test_launch.py`` compares them on every
node of this package's kernel modules).  Applied with the cached launch (``launch._supported``:
Taichi 1.7, and not with ``$TMPS_PLAIN_LAUNCH``).
"""

from __future__ import annotations

from textwrap import TextWrapper

taichi_text_wrapper = None  # the class Taichi's module used before ``install`` (the tests compare the two)


class LineWrapper(TextWrapper):
    """``TextWrapper`` with ``wrap`` computed directly for a printable ASCII line that fits."""

    def wrap(self, text: str) -> list[str]:
        if len(text) <= self.width and text.isascii() and text.isprintable():
            out = text.rstrip()
            return [out] if out else []
        return super().wrap(text)


def install() -> None:
    """Give Taichi 1.7's ``ast_transformer_utils`` the ``LineWrapper`` (the caller checks the version)."""
    global taichi_text_wrapper
    from taichi.lang.ast import ast_transformer_utils

    if ast_transformer_utils.TextWrapper is not LineWrapper:
        taichi_text_wrapper = ast_transformer_utils.TextWrapper
        ast_transformer_utils.TextWrapper = LineWrapper
