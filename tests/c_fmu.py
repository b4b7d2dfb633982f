"""What the tests' hand-written C FMUs share (``test_third_party_fmu.py``, ``test_third_party_types.py``,
``test_third_party_fmi3.py``).

``compile_fmu``: compile one C file against fmpy's FMI headers with the system's compiler and zip it
with its model description into an FMU (skips the test where there is no Linux or no compiler).

``STATE_FUNCTIONS``: the FMU state functions of a model whose instance struct ``MODEL`` holds all its
state in a member ``s`` of type ``State`` and the host's callbacks in ``cb`` (a state is a copy of
``s``, serialised as its bytes), and the derivative functions, which a Co-Simulation FMU without
them answers with fmi2Error. Replace ``MODEL`` with the struct's name.
"""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2.0 and 3.0 C headers."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_fmu(work: Path, model_identifier: str, c_source: str, model_description: str,
                platform: str = "linux64", with_source: bool = False) -> Path:
    """``work/<model_identifier>.fmu``: ``c_source`` compiled (``-shared -fPIC -O2 -lm``, fmpy's headers)
    into ``binaries/<platform>/<model_identifier>.so`` beside ``model_description`` (and the source
    under ``sources/`` with ``with_source``)."""
    if not sys.platform.startswith("linux"):
        pytest.skip("the test builds a Linux binary")
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    source = work / f"{model_identifier}.c"
    source.write_text(c_source)
    lib = work / f"{model_identifier}.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-I", str(fmi_headers()), str(source), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    fmu = work / f"{model_identifier}.fmu"
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", model_description)
        zf.write(lib, f"binaries/{platform}/{model_identifier}.so")
        if with_source:
            zf.write(source, f"sources/{source.name}")
    return fmu


STATE_FUNCTIONS = r"""fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* st) {
    MODEL* m = (MODEL*)c;
    if (*st == NULL) *st = m->cb.allocateMemory(1, sizeof(State));
    if (*st == NULL) return fmi2Error;
    memcpy(*st, &m->s, sizeof(State));
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { memcpy(&((MODEL*)c)->s, st, sizeof(State)); return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* st) { ((MODEL*)c)->cb.freeMemory(*st); *st = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t* size) { *size = sizeof(State); return fmi2OK; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t size) { memcpy(b, st, sizeof(State)); return fmi2OK; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate* st) {
    if (*st == NULL) *st = ((MODEL*)c)->cb.allocateMemory(1, sizeof(State));
    memcpy(*st, b, sizeof(State)); return fmi2OK;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
    const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real du[]) { return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], fmi2Real v[]) { return fmi2Error; }
"""
