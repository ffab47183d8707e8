"""Taichi's source positions without its line wrapping: a shorter start for every run.

Why.  When Taichi 1.7 turns a kernel's Python into its IR (in every process: its offline cache
keeps the compiled code, not the transformed kernel), it formats a position message for every
AST node, "File ..., line N, in f:" plus the source line and a caret line under the node, and
passes each line through ``textwrap.TextWrapper(width=80)``.  The messages are only read when
a kernel fails to compile or an assertion fires, but the wrapping alone is about a quarter of
the transform: the 2 mm dam break made 17,322 ``wrap`` calls before its second step, and its
start (``initialise`` and two steps, offline cache warm) took 2.34-2.45 s with them and
1.98-2.13 s without (``benchmarks/results/speed/FINDINGS_sixth_pass.md``).

What.  ``ASTTransformerContext.get_pos_info`` is replaced by the same message built without
``TextWrapper`` where every line is at most 80 characters wide: then the wrapper returns the
line itself with its trailing blanks dropped, and an empty list for a blank line, and so does
this.  A wider line, or one with a tab, goes to Taichi's own wrapping, so the text is the
same in every case (``tests/test_launch.py`` compares the two on every node of this package's
kernels).  Applied with the cached launch (``launch._supported``: Taichi 1.7, and not with
``$TMPS_PLAIN_LAUNCH``).
"""

from __future__ import annotations

from textwrap import TextWrapper

WIDTH = 80  # Taichi's wrapping width


def _wrapped(text: str) -> list[str]:
    """``TextWrapper(width=80).wrap(text)``, computed directly where the line fits."""
    if len(text) <= WIDTH and "\t" not in text:
        out = text.rstrip()
        return [out] if out.strip() else []
    return TextWrapper(width=WIDTH).wrap(text)


def _gen_line(code: str, hint: str) -> str:
    """Taichi 1.7's ``gen_line`` (``ast_transformer_utils.get_pos_info``) on ``_wrapped``."""
    hint += " " * (len(code) - len(hint))
    code_lines = _wrapped(code)
    hint_lines = _wrapped(hint)
    if not len(code_lines):
        return "\n\n"
    return "".join([c + "\n" + h + "\n" for c, h in zip(code_lines, hint_lines)])


def get_pos_info(self, node) -> str:
    """Taichi 1.7's ``ASTTransformerContext.get_pos_info`` (Python >= 3.8 branch), line for line,
    with ``_gen_line`` for its inner ``gen_line``."""
    msg = f'File "{self.file}", line {node.lineno + self.lineno_offset}, in {self.func.func.__name__}:\n'
    col_offset = self.indent + node.col_offset
    end_col_offset = self.indent + node.end_col_offset
    if node.lineno == node.end_lineno:
        hint = " " * col_offset + "^" * (end_col_offset - col_offset)
        msg += _gen_line(self.src[node.lineno - 1], hint)
    else:
        node_type = node.__class__.__name__
        if node_type in ["For", "While", "FunctionDef", "If"]:
            end_lineno = max(node.body[0].lineno - 1, node.lineno)
        else:
            end_lineno = node.end_lineno
        for i in range(node.lineno - 1, end_lineno):
            last = len(self.src[i])
            while last > 0 and (self.src[i][last - 1].isspace() or not self.src[i][last - 1].isprintable()):
                last -= 1
            first = 0
            while first < len(self.src[i]) and (self.src[i][first].isspace() or not self.src[i][first].isprintable()):
                first += 1
            if i == node.lineno - 1:
                hint = " " * col_offset + "^" * (last - col_offset)
            elif i == node.end_lineno - 1:
                hint = " " * first + "^" * (end_col_offset - first)
            elif first < last:
                hint = " " * first + "^" * (last - first)
            else:
                hint = ""
            msg += _gen_line(self.src[i], hint)
    return msg


taichi_get_pos_info = None  # Taichi's own, kept by ``install`` (the tests compare the two)


def install() -> None:
    """Replace Taichi 1.7's ``get_pos_info`` by this module's (the caller checks the version)."""
    global taichi_get_pos_info
    from taichi.lang.ast import ast_transformer_utils

    ctx = ast_transformer_utils.ASTTransformerContext
    if ctx.get_pos_info is not get_pos_info:
        taichi_get_pos_info = ctx.get_pos_info
        ctx.get_pos_info = get_pos_info
