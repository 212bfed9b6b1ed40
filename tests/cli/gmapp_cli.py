"""The gmapp tool as the tests here run it: GMAPP_CLI names the executable (ctest sets it)."""

import os
import subprocess

CLI = os.environ.get("GMAPP_CLI", "gmapp")


def run(*args, check=True):
    """Runs `gmapp ARGS`; with check, asserts exit code 0 (showing stderr otherwise)."""
    p = subprocess.run([CLI, *args], capture_output=True, text=True)
    if check:
        assert p.returncode == 0, p.stderr
    return p
