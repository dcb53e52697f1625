"""Rebuild pythonfmu3's export library from the C++ sources its installed package ships, with the project's fixes.

The FMI 3.0 Python FMU's binary is pythonfmu3's ``libpythonfmu-export.so``.
Its sources (``pythonfmu3/pythonfmu-export``) are read from the installed
package, copied to a build folder, patched by the replacements below and
compiled with cmake; nothing of them is kept in this repository. Each
replacement must match exactly once, so a pythonfmu3 release that changes
these lines stops the build with a message instead of shipping an unpatched
library.

The fixes (measured causes, issue 14):

1. **Write into a freed block at exit.** The interpreter's keeper is a global
   ``std::shared_ptr`` that C++ destroys at exit; the library's
   ``__attribute__((destructor))`` then assigns to it again, releasing the
   control block a second time (glibc: "corrupted double-linked list", exit
   code 134; segfaults in native hosts). The keeper becomes a pointer that is
   never destroyed, so the destructor's reset is the only release.
2. **Python finalized from the worker thread at unload.** In a native host
   the library calls ``Py_Finalize`` when it is unloaded; scipy's and numpy's
   extension modules do not survive it (scipy's ``_uarray`` state is used
   after it is freed) and numpy cannot be initialized again in the same
   process anyway. The worker now leaves the interpreter initialized, with the
   GIL released, when it is asked to stop.
3. **Misuse answered with Fatal, then a crash.** Any Python exception in a
   call after instantiation threw ``FatalError`` and first destroyed the
   instance's Python objects, so the next call on the instance dereferenced
   freed objects. After instantiation an exception is now an Error (the
   standard's answer to a bad call) and the instance stays usable; its message
   no longer begins "Fatal py exception encountered".

4. **A failed import crashed instantiation.** ``PyErr_Print`` cleared the
   error before it was reported, so a module that could not be imported (numpy
   missing in the host's Python) went on as a NULL pointer: a segfault instead
   of a refused instantiation with the message in the host's log; and the
   class pointer, which the clean-up then releases, had no initializer.

5. **A foreign instantiation token was accepted, and an FMU unpacked
   without its resources folder crashed or hung** ("Empty module name").
   Both now give NULL from instantiation with a message.

6. **Derivatives the model does not have.** A state outside the model's
   domain (past the limit point) raised in ``get_continuous_state_derivatives``
   and left the array as it was with fmi3Error; an integrator that does not
   stop on the status (fmpy's CVode callback) went on with stale numbers. The
   array is now NaN and the status Discard, the standard's answer for a state
   where the derivatives cannot be evaluated; any other exception there (the
   call refused by the call-sequence table, tubular_dea_fmu/calls.py) is an
   Error, the array NaN too.

7. **No values after an Error from a getter.** A getter whose Python raised
   (a getter after a refused initialization, which the table answers with
   no values; an unknown value reference) left the host's array as it was:
   the native FMUs write NaN (0, false, "") with their Error, so that a host
   that ignores statuses shows NaN, not a plausible value; so does this now.

8. **The interface untold.** Both instantiation functions built the same
   Python object, which could not tell a model-exchange instance from a
   co-simulation one, so the table's interface rules (doStep on a
   model-exchange instance, the continuous states on a co-simulation one)
   could not be checked there. The interface ("ModelExchange",
   "CoSimulation") now reaches the Python constructor as ``interface``
   (through ``CppfmuInstantiateSlave``'s unused mimeType argument).

Also: the ``sys.path`` entry's string was leaked on every instantiation.
"""
from __future__ import annotations

import hashlib
import shutil
import subprocess
from pathlib import Path

PATCHES = [
    # 1. the keeper: never destroyed
    ("src/pythonfmu/PySlaveInstance.cpp",
     "    std::shared_ptr<pythonfmu::PyState> pyState{};\n",
     "    // Never destroyed: the library's destructor below is its only release (tubular-dea patch).\n"
     "    std::shared_ptr<pythonfmu::PyState>& pyState = *new std::shared_ptr<pythonfmu::PyState>();\n"),
    # 2. no Py_Finalize from the worker
    ("src/pythonfmu/PyState.hpp",
     "                    PyEval_RestoreThread(mainPyThread);\n                    Py_Finalize();\n",
     "                    // Left initialized (tubular-dea patch): numpy and scipy do not survive Py_Finalize.\n"
     "                    (void)mainPyThread;\n"),
    # 3. exceptions after instantiation: Error, objects kept
    ("src/pythonfmu/PySlaveInstance.cpp",
     "    auto err = PyErr_Occurred();\n    if (err != nullptr) {\n        cleanPyObject();\n",
     "    auto err = PyErr_Occurred();\n    if (err != nullptr) {\n"
     "        const bool constructed = pInstance_ != nullptr;  // tubular-dea patch: keep a live instance\n"
     "        if (!constructed) cleanPyObject();\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "        auto msg = oss.str();\n        throw cppfmu::FatalError(msg.c_str());\n",
     "        auto msg = oss.str();\n"
     "        if (constructed) throw std::runtime_error(msg);  // fmi3Error: the instance stays usable\n"
     "        throw cppfmu::FatalError(msg.c_str());\n"),
    # 4. PyErr_Print cleared the error that handle_py_exception reports: a failed import went on with a NULL
    #    module (segfault); the message is kept for the host's logger instead
    ("src/pythonfmu/PySlaveInstance.cpp",
     "        if (pModule == nullptr) {\n            PyErr_Print();\n",
     "        if (pModule == nullptr) {\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "        if (f == nullptr) {\n            PyErr_Print();\n",
     "        if (f == nullptr) {\n"),
    # 5. a foreign instantiation token, an FMU unpacked without its resources: NULL with a message
    ("src/pythonfmu/PySlaveInstance.cpp",
     "    cppfmu::FMIString instanceName,\n    cppfmu::FMIString,\n    cppfmu::FMIString fmuResourceLocation,\n",
     "    cppfmu::FMIString instanceName,\n    cppfmu::FMIString instantiationToken,\n"
     "    cppfmu::FMIString fmuResourceLocation,\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "    {\n        auto const ensurePyStateAlive = [&]() {\n",
     "    {  // tubular-dea patch: the token and the resources checked before Python is touched\n"
     "        std::ifstream md(resources + \"/../modelDescription.xml\");\n"
     "        std::stringstream text;\n"
     "        text << md.rdbuf();\n"
     "        const std::string xml = text.str();\n"
     "        std::smatch m;\n"
     "        if (std::regex_search(xml, m, std::regex(\"instantiationToken=\\\"([^\\\"]*)\\\"\")) &&\n"
     "            (instantiationToken == nullptr || m[1].str() != instantiationToken)) {\n"
     "            throw cppfmu::FatalError((\"wrong instantiation token \" +\n"
     "                std::string(instantiationToken ? instantiationToken : \"(null)\") + \": this FMU is \" +\n"
     "                m[1].str()).c_str());\n"
     "        }\n"
     "        if (!std::ifstream(resources + \"/slavemodule.txt\").good()) {\n"
     "            throw cppfmu::FatalError((\"no slavemodule.txt in the resources folder '\" + resources +\n"
     "                \"': the FMU was unpacked without its resources\").c_str());\n"
     "        }\n"
     "    }\n"
     "    {\n        auto const ensurePyStateAlive = [&]() {\n"),
    # 4b. pClass_ had no initializer: a failed import released garbage in cleanPyObject
    ("src/pythonfmu/PySlaveInstance.hpp",
     "    PyObject* pClass_;\n",
     "    PyObject* pClass_{};  // tubular-dea patch: released by cleanPyObject even when the import failed\n"),
    # 3b. the message of such an Error does not call itself fatal
    ("src/pythonfmu/PySlaveInstance.cpp",
     "        oss << \"Fatal py exception encountered: \";\n",
     "        oss << (pInstance_ != nullptr ? \"Python raised in \" : \"Fatal py exception encountered: \");"
     "  // tubular-dea patch\n"),
    # 6. derivatives the model does not have (a state outside its domain): Discard, and NaN in the array, so
    #    that an integrator that ignores the status cannot go on with whatever the array held before
    ("src/cppfmu/fmi_functions.cpp",
     "        component->slave->GetContinuousStateDerivatives(derivatives, nStates);\n        return fmi3OK;\n"
     "    } catch (const cppfmu::FatalError& e) {\n        component->logger.Log(fmi3Fatal, \"\", e.what());\n"
     "        return fmi3Fatal;\n    } catch (const std::exception& e) {\n"
     "        component->logger.Log(fmi3Error, \"\", e.what());\n        return fmi3Error;\n",
     "        component->slave->GetContinuousStateDerivatives(derivatives, nStates);\n        return fmi3OK;\n"
     "    } catch (const cppfmu::FatalError& e) {\n        component->logger.Log(fmi3Fatal, \"\", e.what());\n"
     "        return fmi3Fatal;\n    } catch (const std::exception& e) {"
     "  // tubular-dea patch: NaN; Discard outside the domain\n"
     "        for (size_t i = 0; i < nStates; i++) derivatives[i] = std::numeric_limits<double>::quiet_NaN();\n"
     "        // the domain's message is tubular_dea_fmu/instance.py's derivatives(); anything else is a refusal\n"
     "        const bool domain = std::string(e.what()).find(\"outside the model's domain\") != std::string::npos;\n"
     "        component->logger.Log(domain ? fmi3Discard : fmi3Error, \"\", e.what());\n"
     "        return domain ? fmi3Discard : fmi3Error;\n"),
    # 7. a getter that raised: its values NaN (0, false, ""), as the native FMUs write with their Error
    *(("src/cppfmu/fmi_functions.cpp",
       f"        component->slave->Get{name}(vr, nvr, values, nValues);\n        return fmi3OK;\n"
       "    } catch (const cppfmu::FatalError& e) {\n        component->logger.Log(fmi3Fatal, \"\", e.what());\n"
       "        return fmi3Fatal;\n    } catch (const std::exception& e) {\n",
       f"        component->slave->Get{name}(vr, nvr, values, nValues);\n        return fmi3OK;\n"
       "    } catch (const cppfmu::FatalError& e) {\n        component->logger.Log(fmi3Fatal, \"\", e.what());\n"
       "        return fmi3Fatal;\n    } catch (const std::exception& e) {\n"
       f"        for (size_t i = 0; values && i < nValues; i++) values[i] = {fill};  // tubular-dea patch\n")
      for name, fill in (("Float64", "std::numeric_limits<double>::quiet_NaN()"), ("Int32", "0"), ("Int64", "0"),
                         ("UInt64", "0"), ("Boolean", "false"), ("String", '""'))),
    # 8. the interface, told to Python: the instantiation functions pass it as the (unused) mimeType, the
    #    instance keeps it and hands it to the Python constructor (called again by fmi3Reset)
    ("src/cppfmu/fmi_functions.cpp",
     "            fmuResourceLocation,\n            \"application/x-fmu-sharedlibrary\",\n",
     "            fmuResourceLocation,\n"
     "            \"CoSimulation\",  // tubular-dea patch: the interface, for Python\n"),
    ("src/cppfmu/fmi_functions.cpp",
     "            resourcePath,\n            \"application/x-fmu-sharedlibrary\",\n",
     "            resourcePath,\n            \"ModelExchange\",  // tubular-dea patch: the interface, for Python\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",  # after patch 5
     "    cppfmu::FMIString fmuResourceLocation,\n    cppfmu::FMIString,\n    cppfmu::FMIFloat64,\n",
     "    cppfmu::FMIString fmuResourceLocation,\n    cppfmu::FMIString interfaceType,  // tubular-dea patch\n"
     "    cppfmu::FMIFloat64,\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "            instanceName, resources, logger, visible, pyState);\n",
     "            instanceName, resources, logger, visible, pyState, interfaceType ? interfaceType : \"\");\n"),
    ("src/pythonfmu/PySlaveInstance.hpp",
     "const cppfmu::Logger& logger, bool visible, std::shared_ptr<IPyState> pyState);\n",
     "const cppfmu::Logger& logger, bool visible, std::shared_ptr<IPyState> pyState,\n"
     "        std::string interfaceType = \"\");  // tubular-dea patch: the interface, for Python\n"),
    ("src/pythonfmu/PySlaveInstance.hpp",
     "    const cppfmu::Logger& logger_;\n",
     "    const cppfmu::Logger& logger_;\n    const std::string interface_;  // tubular-dea patch\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "const cppfmu::Logger& logger, const bool visible, std::shared_ptr<IPyState> pyState)\n",
     "const cppfmu::Logger& logger, const bool visible, std::shared_ptr<IPyState> pyState,\n"
     "    std::string interfaceType)  // tubular-dea patch: the interface, for Python\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "    , visible_(visible)\n{\n",
     "    , visible_(visible)\n    , interface_(std::move(interfaceType))  // tubular-dea patch\n{\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "    PyObject* kwargs = Py_BuildValue(\"{ss,ss,sn,si}\",\n",
     "    PyObject* kwargs = Py_BuildValue(\"{ss,ss,sn,si,ss}\",  // tubular-dea patch: the interface\n"),
    ("src/pythonfmu/PySlaveInstance.cpp",
     "        \"visible\", visible_);\n",
     "        \"visible\", visible_,\n        \"interface\", interface_.c_str());\n"),
    # the leaked sys.path string
    ("src/pythonfmu/PySlaveInstance.cpp",
     "        int success = PyList_Insert(sys_path, 0, PyUnicode_FromString(resources_.c_str()));\n",
     "        PyObject* resources_path = PyUnicode_FromString(resources_.c_str());\n"
     "        int success = PyList_Insert(sys_path, 0, resources_path);\n"
     "        Py_XDECREF(resources_path);\n"),
]

LIBRARY = "libpythonfmu-export.so"


def sources() -> Path:
    """The export library's sources inside the installed pythonfmu3 package."""
    import pythonfmu3

    src = Path(pythonfmu3.__file__).parent / "pythonfmu-export"
    if not (src / "CMakeLists.txt").exists():
        raise RuntimeError(f"pythonfmu3 at {src.parent} ships no export-library sources: cannot apply the fix")
    return src


def fingerprint() -> str:
    """A hash of the installed sources and of the patches (the cache key of the built library)."""
    h = hashlib.sha256()
    for f in sorted(sources().rglob("*")):
        if f.is_file() and f.suffix in (".cpp", ".hpp", ".h", ".txt"):
            h.update(f.read_bytes())
    h.update(repr(PATCHES).encode())
    return h.hexdigest()[:16]


def patch(tree: Path) -> None:
    for rel, old, new in PATCHES:
        f = tree / rel
        text = f.read_text()
        if text.count(old) != 1:
            raise RuntimeError(f"pythonfmu3's {rel} changed: the fix for it no longer applies (looked for "
                               f"{old.strip()[:60]!r}); check the new release against tubular-dea issue 14")
        f.write_text(text.replace(old, new))


def build(cache: Path) -> Path:
    """The patched library, built with cmake into ``cache`` (reused while the sources are the same)."""
    out = Path(cache) / f"pythonfmu3-export-{fingerprint()}" / LIBRARY
    if out.exists():
        return out
    tree = out.parent / "src"
    if tree.exists():
        shutil.rmtree(tree)
    shutil.copytree(sources(), tree)
    patch(tree)
    build_dir = out.parent / "cmake"
    run = dict(check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "-S", str(tree), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release"], **run)
    subprocess.run(["cmake", "--build", str(build_dir), "--parallel", "2"], **run)
    built = next((tree.parent / "resources" / "binaries").rglob(LIBRARY))
    shutil.copy(built, out)
    return out
