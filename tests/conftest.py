import functools
import os

import pytest

# Headless rendering: MuJoCo picks its GL backend when first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

#: Set to 1 (as CI does) to make a test that needs OpenGL fail, not skip, where no context can be made.
REQUIRE_GL = "VF_REQUIRE_GL"


@functools.cache
def _gl_context_error() -> str:
    """Why no OpenGL context can be made here, or the empty string if one can."""
    try:
        import mujoco

        ctx = mujoco.GLContext(32, 32)
        ctx.make_current()
        ctx.free()
    except Exception as exc:  # noqa: BLE001 - any failure means no usable GL here
        return f"{type(exc).__name__}: {exc}"
    return ""


def require_gl() -> None:
    """Skip the calling test when no OpenGL context can be made -- or fail it if ``VF_REQUIRE_GL=1``."""
    error = _gl_context_error()
    if error:
        message = (f"no OpenGL context ({error}); install libegl1 libegl-mesa0 libgl1-mesa-dri and set "
                   f"MUJOCO_GL=egl (MUJOCO_GL={os.environ.get('MUJOCO_GL')!r})")  # fmt: skip
        if os.environ.get(REQUIRE_GL) == "1":
            pytest.fail(f"{message}; {REQUIRE_GL}=1 requires one")
        pytest.skip(message)


@pytest.fixture
def gl() -> None:
    """Use in every test that renders off-screen: :func:`require_gl`."""
    require_gl()


#: Set to 1 (as CI does) to make the session fail if any test was skipped: CI cannot pass by skipping.
NO_SKIPS = "VF_NO_SKIPS"
_skipped: list[str] = []


def pytest_runtest_logreport(report) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):  # xfail is reported as a skip; it is not one
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        _skipped.append(f"{report.nodeid}: {reason}")


def pytest_sessionfinish(session, exitstatus) -> None:
    if os.environ.get(NO_SKIPS) == "1" and _skipped and exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    if os.environ.get(NO_SKIPS) == "1" and _skipped:
        terminalreporter.section(f"{NO_SKIPS}=1: skipped tests fail the session")
        for line in _skipped:
            terminalreporter.write_line(line)


#: The slow tier's longest tests (the soak: about 10 min; the kernel mutants: a compile each), started first so that
#: parallel workers (``-n auto``) finish together instead of one starting the soak when the others are done.
LONGEST_FIRST = ("tests/test_soak.py", "tests/phase/test_kernel_mutants.py")


def pytest_collection_modifyitems(session, config, items) -> None:
    items.sort(key=lambda item: not item.nodeid.startswith(LONGEST_FIRST))  # stable: the rest keep their order
