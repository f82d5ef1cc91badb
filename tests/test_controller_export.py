"""The controller export's rewrite of GALEC's whole-array copies (``controller_export._inline_copies``).

The rewrite must move exactly the bytes the generated loops moved: checked here on the committed
FMU's own block C (every held matrix copied as one block, no row loop left, the macros in place)
and on a block whose code is not as expected (refused with the file's name). The FMU's numbers
being unchanged by it is the bit-for-bit comparison of the campaigns (modelica/README.md).
"""
from __future__ import annotations

import re
import zipfile

import pytest

from mvp.fmu import controller_export
from mvp.paths import source_fmu

#: a held matrix's pre() copy as GALEC writes it (rows x cols, row by row)
ROW_LOOP = """    for (int32_t rumoca_galec_copy_0 = INT32_C(0);
        rumoca_galec_copy_0 < INT32_C(48);
        ++rumoca_galec_copy_0) {
        rumoca_galec_copy_real(INT32_C(6), self->previous_Hre[rumoca_galec_copy_0], self->Hre[rumoca_galec_copy_0]);
    }
"""


def test_committed_block_copies_held_matrices_whole():
    with zipfile.ZipFile(source_fmu("Controller")) as zf:
        code = zf.read("sources/MVP_Controller.c").decode()
    assert code.count("#define rumoca_galec_copy_real(count, target, source) ((void)memmove(") == 1
    # no row-by-row pre() copy is left; Hre (48 x 6) is one copy of 288 floats
    assert not re.search(r"rumoca_galec_copy_real\(INT32_C\(\d+\), self->previous_\w+\[rumoca_galec_copy_0\]", code)
    assert "rumoca_galec_copy_real(INT32_C(288), &self->previous_Hre[0][0], &self->Hre[0][0]);" in code


def test_rewrite_of_a_row_loop(tmp_path):
    block = tmp_path / "MVP_Controller.c"
    block.write_text('#include "rumoca_galec_kernels.h"\n\nvoid f(void) {\n' + ROW_LOOP + "}\n")
    controller_export._inline_copies(block)
    code = block.read_text()
    assert "for (" not in code
    assert "    rumoca_galec_copy_real(INT32_C(288), &self->previous_Hre[0][0], &self->Hre[0][0]);" in code
    assert code.index("#define rumoca_galec_copy_real") > code.index('#include "rumoca_galec_kernels.h"')


def test_unexpected_code_is_refused(tmp_path):
    block = tmp_path / "MVP_Controller.c"
    block.write_text("void f(void) {\n" + ROW_LOOP + "}\n")      # no kernels include
    with pytest.raises(ValueError, match="MVP_Controller.c"):
        controller_export._inline_copies(block)
