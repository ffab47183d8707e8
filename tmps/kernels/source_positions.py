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

And once a function.  Taichi reads a ti.func's source again (``inspect.getsourcelines``, which
tokenises the file's lines to find the block) and passes each of its lines through
``textwrap.fill`` every time it inlines it: 121 reads to the end of a dam break's first step,
for about 50 functions.  ``install`` gives Taichi's ``kernel_impl`` a ``getsourcelines`` that
reads a function once a process and a ``textwrap`` whose ``fill`` remembers each line's result,
and ``LineWrapper`` remembers the lines it hands to ``TextWrapper.wrap``: the same text each
time, so the same IR and the same offline-cache keys.  The transform's CPU seconds to the end
of step 1, 0.570 -> 0.461 s (dam break, medians of 9 processes in turn,
``benchmarks/results/speed/FINDINGS_startup.md``).
"""

from __future__ import annotations

from textwrap import TextWrapper

taichi_text_wrapper = None  # the class Taichi's module used before ``install`` (the tests compare the two)


class LineWrapper(TextWrapper):
    """``TextWrapper`` with ``wrap`` computed directly for a printable ASCII line that fits, and
    remembered for any other line (a ti.func's lines come again at each place it is inlined)."""

    _wrapped: dict = {}  # (width, text) -> TextWrapper.wrap's lines, for the lines that take it

    def wrap(self, text: str) -> list[str]:
        if len(text) <= self.width and text.isascii() and text.isprintable():
            out = text.rstrip()
            return [out] if out else []
        key = (self.width, text)
        lines = self._wrapped.get(key)
        if lines is None:
            lines = self._wrapped[key] = super().wrap(text)
        return list(lines)


_sources: dict = {}  # function -> (its source lines, first line): the same in a process's every inlining
_filled: dict = {}  # a source line -> ``textwrap.fill(line, tabsize=4, width=9999)``


def getsourcelines(fn):
    """Taichi's ``getsourcelines``, once per function: Taichi reads and tokenises a ti.func's source
    again each time it inlines it (121 times in a dam break's first step)."""
    hit = _sources.get(fn)
    if hit is None:
        hit = _sources[fn] = taichi_getsourcelines(fn)
    return list(hit[0]), hit[1]


class _Textwrap:
    """The ``textwrap`` Taichi's ``kernel_impl`` sees: ``fill`` remembered for the one call it makes
    (each source line of a function it transforms, with tabsize=4, width=9999), the rest as it is."""

    def __getattr__(self, name):
        import textwrap

        return getattr(textwrap, name)

    @staticmethod
    def fill(text, width=70, **kwargs):
        import textwrap

        if width != 9999 or kwargs != {"tabsize": 4}:
            return textwrap.fill(text, width=width, **kwargs)
        out = _filled.get(text)
        if out is None:
            out = _filled[text] = textwrap.fill(text, width=width, **kwargs)
        return out


taichi_getsourcelines = None


def install() -> None:
    """Give Taichi 1.7's ``ast_transformer_utils`` the ``LineWrapper`` (the caller checks the version)."""
    global taichi_text_wrapper
    from taichi.lang.ast import ast_transformer_utils

    if ast_transformer_utils.TextWrapper is not LineWrapper:
        taichi_text_wrapper = ast_transformer_utils.TextWrapper
        ast_transformer_utils.TextWrapper = LineWrapper
    global taichi_getsourcelines
    from taichi.lang import kernel_impl

    if kernel_impl.getsourcelines is not getsourcelines:  # and a ti.func's source read once a process
        taichi_getsourcelines = kernel_impl.getsourcelines
        kernel_impl.getsourcelines = getsourcelines
        kernel_impl.textwrap = _Textwrap()
