"""Shared fixtures: the shared meshes (../shared/meshes) and the CLI built beside the module.

A test that needs ../shared skips with a loud message when it is absent, and fails under CI=true.
"""
import os
import subprocess
import json

import numpy as np
import pytest

MESH_DIR = os.environ.get("UVBRUSH_MESH_DIR", os.path.join(os.path.dirname(__file__), "../../../shared/meshes"))
CLI = os.environ.get("UVBRUSH_CLI", "")


def shared_mesh(name):
    path = os.path.join(MESH_DIR, name)
    if not os.path.exists(path):
        msg = f"SKIPPED LOUDLY: shared mesh {path} is absent (../shared is not beside the repo)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg + " and CI=true")
        pytest.skip(msg)
    return path


def run_cli(*args):
    if not CLI:
        pytest.fail("UVBRUSH_CLI is not set (run the tests through ctest)")
    out = subprocess.run([CLI, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def signed_areas(uv, faces):
    a, b, c = uv[faces[:, 0]], uv[faces[:, 1]], uv[faces[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


@pytest.fixture(scope="session")
def fandisk():
    import uvbrush
    path = shared_mesh("fandisk.obj")
    V, F = uvbrush.load(path)
    return path, V, F
