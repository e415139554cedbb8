"""The runtime apart from the tool: the symbols libmultiact.a defines.

Every external symbol the library defines is `multiact_...` (the C API) or in
namespace multiact; weak symbols may also be instantiations of the C++
standard library's templates. No drawing (render, GIF, PNG, heatmap) or
ParamGate fitting code is in the library: that is the tool's (examples/cli).
The same classifier run on the CLI binary must find the tool's code, so the
check can fail."""
import os
import re
import shutil
import subprocess
import unittest

BUILD = os.environ.get("MULTIACT_BUILD", "build")
LIB = os.path.join(BUILD, "libmultiact.a")
CLI = os.path.join(BUILD, "multiact")

TOOL_CODE = re.compile(r"render|gif|png|heatmap|stbi|filmstrip|draw_(line|disc|text|label)|camera_look|"
                       r"fit_paramgate|fit_thresholds|kmeans|cross_validate|gate_fit|calib")
OURS = re.compile(r"^(multiact_|multiact::|(typeinfo|typeinfo name|vtable|guard variable) for multiact::)")


def symbols(path):
    out = subprocess.run(["nm", "-C", "--defined-only", path], check=True, capture_output=True, text=True).stdout
    syms = []
    for line in out.splitlines():
        m = re.match(r"^[0-9a-fA-F]+ (\S) (.*)$", line)
        if m:
            syms.append((m.group(1), m.group(2)))
    return syms


def offenders(syms):
    """(tool code found, external symbols outside multiact and the standard library)."""
    tool = sorted({name for _, name in syms if TOOL_CODE.search(name)})
    foreign = set()
    for kind, name in syms:
        if not (kind.isupper() or kind == "u"):
            continue  # local
        if OURS.match(name):
            continue
        weak = kind in "WVu"
        if weak and re.match(r"^[\w:<>*& ]*\bmultiact::", name):
            continue  # an inline or template function of ours, demangled with its return type
        if weak and (name.startswith("DW.ref.") or "std::" in name or "__gnu_cxx::" in name):
            continue  # the C++ runtime's template instantiations and unwinding references
        if weak and name == "__clang_call_terminate":
            continue  # clang's helper for an exception leaving a noexcept function (one per object, merged)
        foreign.add(f"{kind} {name}")
    return tool, sorted(foreign)


@unittest.skipUnless(shutil.which("nm"), "nm (binutils) is not installed")
class LibSymbols(unittest.TestCase):
    def test_library_holds_only_the_runtime(self):
        syms = symbols(LIB)
        self.assertGreater(len(syms), 500)
        tool, foreign = offenders(syms)
        self.assertEqual(tool, [], "tool code in the library")
        self.assertEqual(foreign, [], "external symbols outside multiact_/namespace multiact")
        names = {name for _, name in syms}
        for api in ("multiact_generate", "multiact_model_load", "multiact_paramgate_write", "multiact_write_results_npy"):
            self.assertIn(api, names)

    def test_the_classifier_finds_the_tools_code(self):
        tool, _ = offenders(symbols(CLI))
        self.assertTrue(any("render_frame" in t for t in tool), tool[:5])
        self.assertTrue(any("fit_paramgate" in t for t in tool), tool[:5])
        _, foreign = offenders([("T", "stbi_write_png_to_func"), ("T", "multiact_generate"), ("W", "std::vector<int>::~vector()")])
        self.assertEqual(foreign, ["T stbi_write_png_to_func"])


if __name__ == "__main__":
    unittest.main()
