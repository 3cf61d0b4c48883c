"""Test configuration: float64 everywhere, CPU, strict dtype promotion and no implicit rank promotion.

``jax_numpy_dtype_promotion = "strict"`` makes any implicit mixing of dtypes (an int32 index array added to a
float64, a float32 constant in a float64 expression) an error instead of a silent promotion, and
``jax_numpy_rank_promotion = "raise"`` makes an implicit broadcast between arrays of different rank an error, so
that a shape slip cannot pass as a broadcast. Both hold for every test of the suite (house style, STYLE.md).
"""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
#: The suite compiles with XLA's backend (LLVM) optimisation level 0 unless ``STARISS_TEST_XLA_OPT0=0``: the suite
#: is dominated by compilation, and level 0 compiled tests/test_phase2.py's N = 0 checks in ~17 % less CPU
#: (43.6 -> 36.2 CPU s, session 7) for slower compiled code and other round-off (every tolerance of the suite is
#: a bound that holds for any rounding: docs/testing.md). Read before JAX's backend starts (the flags are read
#: then), so it reaches every compilation of the suite and its subprocesses. The command line is not affected.
XLA_OPT0_ENV = "STARISS_TEST_XLA_OPT0"
if os.environ.get(XLA_OPT0_ENV, "1") not in ("", "0"):
    from tests.helpers import XLA_OPT0_FLAG

    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " " + XLA_OPT0_FLAG).strip()
#: ``--xla_cpu_use_fusion_emitters=false`` unless ``STARISS_TEST_XLA_LEGACY_EMITTERS=0``: XLA:CPU then emits the
#: fused loops with its older elemental IR emitters instead of the MLIR fusion emitters, which halved the CPU time
#: of a closed-loop test that is one compilation (test_sim_actuators.py cmg3pm: 27.8 -> 14.0 CPU s, session 8,
#: docs/testing.md). The same HLO and arithmetic, other code generation (and possibly other rounding: every
#: tolerance of the suite holds for any rounding). Reaches the subprocesses through XLA_FLAGS, as level 0 does.
#: The flag is set by the package's own gate, :func:`stariss_jax.xla_flags.apply` (run when ``stariss_jax`` is
#: imported): only for the jaxlib versions known to accept it, since an XLA that does not know a flag aborts the
#: process at start-up. ``STARISS_TEST_XLA_LEGACY_EMITTERS=0`` becomes the package's
#: ``STARISS_XLA_LEGACY_EMITTERS=0``, so that the command line's per-compilation option
#: (:func:`~stariss_jax.compilation_cache.compiler_options`) follows the suite's choice and its programs and the
#: library's jitted ones are compiled alike (bitwise comparisons hold); both reach the subprocesses.
#: ``JAX_EXEC_TIME_OPTIMIZATION_EFFORT=-1`` (JAX's ``jax_exec_time_optimization_effort``, a field of every
#: compilation's options) unless ``STARISS_TEST_XLA_FAST_COMPILE=0``: XLA:CPU spends less on its HLO passes.
#: Measured (session 9, docs/testing.md): ``phase1-baseline``'s 100-step simulate program compiles in 3.8-4.2 vs
#: 5.0 CPU s, its reverse-mode gradient in 6.2-7.7 vs 6.8-8.4, with bitwise the same results in both. An
#: environment variable, so that it reaches the subprocesses (notebook kernel, command line, study scripts);
#: the ``xla_full_opt`` tests below compile at effort 0, as the command line does.
XLA_FAST_COMPILE_ENV = "STARISS_TEST_XLA_FAST_COMPILE"
if os.environ.get(XLA_FAST_COMPILE_ENV, "1") not in ("", "0"):
    os.environ.setdefault("JAX_EXEC_TIME_OPTIMIZATION_EFFORT", "-1")
XLA_LEGACY_EMITTERS_ENV = "STARISS_TEST_XLA_LEGACY_EMITTERS"
if os.environ.get(XLA_LEGACY_EMITTERS_ENV, "1") in ("", "0"):
    os.environ["STARISS_XLA_LEGACY_EMITTERS"] = "0"
from stariss_jax import compilation_cache  # noqa: E402  (starts no JAX backend; the import sets the XLA flags)

# One BLAS thread per process. The NumPy references (stariss_jax/reference/) multiply many small matrices
# (34 x 570 per Kane evaluation); with OpenBLAS's default of one thread per core, two xdist workers (and the
# XLA threads beside them) oversubscribe the two cores and each small product waits for spinning threads:
# a flexible-reference RK4 step took 420 ms with the default threads and 44 ms with one, same loaded machine.
# The environment variables reach the xdist workers and the subprocesses (notebook kernel, study scripts),
# which load BLAS after this; threadpoolctl limits the libraries this process has already loaded (a pytest
# plugin imports numpy before this file runs).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=int(os.environ["OPENBLAS_NUM_THREADS"]), user_api="blas")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")
jax.config.update("jax_numpy_rank_promotion", "raise")
if "JAX_EXEC_TIME_OPTIMIZATION_EFFORT" in os.environ:  # in case a plugin imported JAX before this file set it
    jax.config.update("jax_exec_time_optimization_effort", float(os.environ["JAX_EXEC_TIME_OPTIMIZATION_EFFORT"]))

import stariss_jax  # noqa: E402,F401
from stariss_jax import gc_thresholds  # noqa: E402

# Fewer cyclic collections in the workers, which trace thousands of programs: CPython's default thresholds
# spent 6-8 % of a worker's CPU in the collector (stariss_jax/gc_thresholds.py; docs/testing.md, "Session 11").
gc_thresholds.raise_for_tracing()

# The persistent compilation cache (issue 10): modules and the two xdist workers share compiled programs, and
# jax.clear_caches() below then costs a disk read instead of a compilation. A folder inside the checkout, so a
# fresh clone (CI) starts cold; STARISS_JAX_CACHE moves or disables it as for the command line.
#: The suite stores every compiled program, however short its compile (the command line keeps the library's
#: 0.1 s, ``compilation_cache.MIN_COMPILE_TIME_S``): a process's first eager call of an operation on a new shape
#: compiles a one-operation program (~15 ms of XLA compile and ~6 ms of lowering; the suite makes ~8000 of them,
#: ~13 % of its CPU, docs/testing.md "Session 12"), and the other worker and the command-line and notebook
#: subprocesses then load the same program (~2 ms) instead of compiling it again. Set through the package's
#: environment variable, so that the command line run inside a test (``cli.main``, which enables the cache
#: again) and the subprocesses keep it; ``STARISS_JAX_CACHE_MIN_COMPILE_S`` set by hand wins (for measuring).
os.environ.setdefault(compilation_cache.MIN_COMPILE_ENV_VAR, "0")
if compilation_cache.ENV_VAR in os.environ:
    _cache = compilation_cache.enable()
else:
    _cache = compilation_cache.enable(os.path.join(os.path.dirname(os.path.dirname(__file__)), ".jax-cache"))
if _cache is not None:
    # The same folder for the JAX processes the tests start (the command line reads STARISS_JAX_CACHE; the
    # notebook kernel and the study scripts read JAX's own variables), so that they load what the suite compiled.
    os.environ[compilation_cache.ENV_VAR] = str(_cache)
    os.environ["JAX_COMPILATION_CACHE_DIR"] = str(_cache)
    os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = str(jax.config.jax_persistent_cache_min_compile_time_secs)
    os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"


import pytest  # noqa: E402

from jax._src import compiler as _jax_compiler  # noqa: E402

#: XLA backend optimisation level of the programs compiled in this process while a test marked
#: ``@pytest.mark.xla_full_opt`` runs (XLA's default, 3), over the suite's level 0 (``XLA_FLAGS`` above): a test
#: whose cost is running a long compiled program (thousands of steps) rather than compiling it. The level is set
#: on the compile options of each compilation (``debug_options.xla_backend_optimization_level``, which the
#: flags only initialise); the persistent cache keys on those options, so a program compiled at one level is
#: never loaded for the other. A test-only hook on JAX's private ``compiler.get_compile_options``; where JAX
#: no longer has it the marker does nothing (the tests still pass, only slower).
XLA_FULL_OPT_LEVEL = 3
#: ``STARISS_TEST_XLA_FULL_OPT=0`` ignores the marker (every test at the suite's level: for measuring the marker).
XLA_FULL_OPT_ENV = "STARISS_TEST_XLA_FULL_OPT"
_xla_level_override: list[int] = []
_get_compile_options = getattr(_jax_compiler, "get_compile_options", None)


def _compile_options_with_level(*args, **kwargs):
    options = _get_compile_options(*args, **kwargs)
    if _xla_level_override:
        options.executable_build_options.debug_options.xla_backend_optimization_level = _xla_level_override[-1]
        options.executable_build_options.exec_time_optimization_effort = 0.0  # full HLO optimisation too
    return options


if _get_compile_options is not None:
    _jax_compiler.get_compile_options = _compile_options_with_level


@pytest.fixture(autouse=True)
def _xla_level_for_marked_tests(request):
    """Compile at :data:`XLA_FULL_OPT_LEVEL` during a test marked ``xla_full_opt`` (setup, call, teardown), in this
    process and in the subprocesses it starts. A module-scoped fixture is set up before this one: one that starts
    a long subprocess uses :func:`tests.helpers.full_opt_subprocesses` itself."""
    if request.node.get_closest_marker("xla_full_opt") is None or os.environ.get(XLA_FULL_OPT_ENV) == "0":
        yield
        return
    from tests.helpers import full_opt_subprocesses

    _xla_level_override.append(XLA_FULL_OPT_LEVEL)
    try:
        with full_opt_subprocesses():  # and the subprocesses the test starts (command line, study scripts)
            yield
    finally:
        _xla_level_override.pop()


#: Resident memory [bytes] above which a finished test module drops JAX's in-memory compilation caches.
#: Below it the compiled programs stay, so that the modules of a worker that simulate the same structure (a
#: canonical case, one step count) trace and load it once; two workers must fit the machine's memory together.
CLEAR_CACHES_ABOVE_BYTES = 3 * 2**30


def _resident_bytes() -> float:
    """This process's resident set size [bytes] (Linux /proc; infinite where it cannot be read, so that the
    caches are then dropped after every module as before)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return float("inf")


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code_under_memory_pressure():
    """After each test module, drop JAX's compilation caches only when this worker's resident memory exceeds
    :data:`CLEAR_CACHES_ABOVE_BYTES` (a long session that keeps every executable alive once made an XLA compile
    crash); the persistent cache above then turns a recompilation into a disk read."""
    yield
    if _resident_bytes() > CLEAR_CACHES_ABOVE_BYTES:
        jax.clear_caches()


#: Test files in decreasing order of their cost in a cold run (CPU seconds, measured: docs/testing.md). xdist
#: (``--dist loadgroup --no-loadscope-reorder``, pyproject addopts) hands whole groups to the two workers in
#: collection order (two groups each to start, the next one to a worker as it runs out), so the longest start
#: first and the short ones fill in at the end (longest processing time first): the two workers finish together
#: instead of one waiting for a long file started last. Order from the per-file CPU tables of docs/testing.md;
#: session 7 added the Phase II / Phase III files (collected in file order before, i.e. in the middle or at the
#: end: test_phase2.py with its 200-s conservation run, test_phase2_gradients.py, test_phase3.py, ...) and the
#: new files of that session at an estimated place (a name that does not exist is ignored).
HEAVY_FIRST = (
    "test_flexible_sim.py",  # with the gradient group (test_cli's sensitivity test joins it)
    # third group in collection order: xdist hands it to the worker of the 2-test gradient group at the start (a
    # worker with <= 2 pending tests gets the next group), so the quickstart kernel runs after that group and
    # loads its gradient programs from the persistent cache (the notebook's sensitivity cell is gradient_case's)
    "test_notebook_and_study.py",
    "test_sim_actuators.py",  # the verify-closed-loop group (test_verify_all's closed-loop cases join it)
    "test_solvers.py",
    "test_verify_all.py",  # the verify-structures-orbit-data, verify-phase2 and verify-phase3 groups
    "test_analysis.py",
    "test_actuators_flexible.py",
    "test_cli.py",
    "test_studies.py",
    "test_phase1_physics.py",
    "test_analysis_batch.py",  # subprocesses: batch runs, two of them under jax.distributed
    "test_studies_phase3.py",  # session 7: Phase III map forward-mode batch (~119 CPU s cold) + MC layouts (~35)
    "test_phase2.py",  # its 200-s phase2-free conservation run (24 CPU s: xla_full_opt, legacy emitters), N = 0 checks
    "test_flexible_reference.py",
    "test_structural_design.py",
    "test_phase3_cli.py",  # session 7: ~78 CPU s cold (the spin-rate sweep batch and its unbatched runs)
    "test_phase2_synthetic.py",  # session 7: ~75 CPU s cold
    "test_phase3.py",
    "test_phase2_cli.py",
    "test_phase1_reference.py",
    "test_phase3_complex.py",
    "test_phase2_vs_references.py",
    "test_phase2_references.py",
    "test_phase3_loads.py",
    "test_compile_exported.py",  # session 7: ~33 CPU s cold
    "test_phase3_energy.py",  # session 7: ~15 CPU s cold
    # new in session 7 (other branches), place estimated: CLI runs and sweeps, reference comparisons
    "test_phase3_hybrid_vs_complex.py",
    "test_phase3_prestress.py",
    "test_flexible_verify.py",
    "test_phase2_nastran3.py",
    "test_wheel_install.py",
    "test_traced_config.py",
    "test_multibody_extension.py",
    "test_flexible_rebuilt.py",
)


def pytest_collection_modifyitems(session, config, items):
    """Heavy files first (:data:`HEAVY_FIRST`), and every test without an explicit ``xdist_group`` in the group
    of its file: a file runs in one worker (its module fixtures and compiled programs are shared), as with
    ``--dist loadfile``, while a test marked ``@pytest.mark.xdist_group(name)`` joins the tests of other files
    that compile the same program (one compilation) or splits a long file in two (balance)."""
    rank = {name: i for i, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(HEAVY_FIRST)))  # stable: file order kept otherwise
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.path.name))


#: ``STARISS_TEST_CPU_LOG=<file>`` appends one tab-separated line per test phase to that file: node id, phase
#: (setup / call / teardown), CPU seconds of this process (user + system, every thread: XLA compiles on its own
#: threads) and CPU seconds of its waited-for child processes (the command line, the notebook kernel). CPU
#: time, not wall time, because the machines the suite runs on are shared (docs/testing.md, "CI time").
CPU_LOG_ENV = "STARISS_TEST_CPU_LOG"


def _cpu_seconds() -> tuple[float, float]:
    import resource

    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


#: ``STARISS_TEST_COMPILE_LOG=<file>`` appends one tab-separated line per test phase that compiled: node id,
#: phase, the number of XLA backend compilations (a persistent-cache hit counts: JAX times the load as the
#: compilation), their seconds, and the compiled functions' names with their seconds (``name:s,...``). Two
#: tests that list the same name with similar seconds are candidates for one shared program (docs/testing.md).
COMPILE_LOG_ENV = "STARISS_TEST_COMPILE_LOG"
_compiles: list[tuple[str, float]] = []


def _on_compile_event(event, duration, **kwargs):
    if event == "/jax/core/compile/backend_compile_duration":
        _compiles.append((str(kwargs.get("fun_name", "?")), duration))


if os.environ.get(COMPILE_LOG_ENV):
    jax.monitoring.register_event_duration_secs_listener(_on_compile_event)


def _log_cpu(item, phase):
    path = os.environ.get(CPU_LOG_ENV)
    compile_path = os.environ.get(COMPILE_LOG_ENV)
    if not path and not compile_path:
        yield
        return
    self0, kids0 = _cpu_seconds()
    n0 = len(_compiles)
    yield
    self1, kids1 = _cpu_seconds()
    if path:
        with open(path, "a") as f:
            f.write(f"{item.nodeid}\t{phase}\t{self1 - self0:.2f}\t{kids1 - kids0:.2f}\n")
    new = _compiles[n0:]
    if compile_path and new:
        names = ",".join(f"{name}:{secs:.1f}" for name, secs in new)
        with open(compile_path, "a") as f:
            f.write(f"{item.nodeid}\t{phase}\t{len(new)}\t{sum(s for _, s in new):.1f}\t{names}\n")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    yield from _log_cpu(item, "setup")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    yield from _log_cpu(item, "call")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item):
    yield from _log_cpu(item, "teardown")
