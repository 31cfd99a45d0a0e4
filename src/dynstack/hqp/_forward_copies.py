"""A numba compiler pipeline for drivers built of inlined stages.

numba inlines an ``inline='always'`` function by assigning the caller's arguments to the
callee's parameters, ``param = arg``: a copy that the lowering pays with one reference
count increment and decrement per array it holds (a call each, even for an unmanaged
view). A driver that passes named structures of arrays to a dozen stages per pass pays
thousands of them per solve. :class:`ForwardCopies` runs after numba's SSA reconstruction
and replaces such copies by the value copied (x = y, both defined once: every use of x
reads y), so that a stage reads the caller's structures directly, as a single function
would. A driver is compiled with ``njit(pipeline_class=StageDriverCompiler)``.
"""

from numba.core import ir
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.ir_utils import build_definitions, replace_var_names
from numba.core.untyped_passes import ReconstructSSA


@register_pass(mutates_CFG=False, analysis_only=False)
class ForwardCopies(FunctionPass):
    """Replace the uses of x by y and drop x = y, for variables x and y of one definition
    each (after SSA reconstruction: the parameter bindings of inlined functions)."""

    _name = "dynstack_forward_copies"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        blocks = state.func_ir.blocks
        definitions = {}
        for block in blocks.values():
            for stmt in block.body:
                if isinstance(stmt, ir.Assign):
                    definitions[stmt.target.name] = definitions.get(stmt.target.name, 0) + 1
        copies = {}
        for block in blocks.values():
            for stmt in block.body:
                if (isinstance(stmt, ir.Assign) and isinstance(stmt.value, ir.Var)
                        and definitions[stmt.target.name] == 1
                        and definitions.get(stmt.value.name, 0) == 1
                        and not stmt.target.name.startswith("$")
                        and stmt.target.name != stmt.value.name):
                    copies[stmt.target.name] = stmt.value.name
        if not copies:
            return False
        for block in blocks.values():
            block.body = [stmt for stmt in block.body
                          if not (isinstance(stmt, ir.Assign) and stmt.target.name in copies)]
        replace_var_names(blocks, copies)
        state.func_ir._definitions = build_definitions(blocks)
        return True


class StageDriverCompiler(CompilerBase):
    """numba's nopython pipeline with :class:`ForwardCopies` after SSA reconstruction."""

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(ForwardCopies, ReconstructSSA)
        pm.finalize()
        return [pm]
