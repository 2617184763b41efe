"""The plugin runs OpenCV's functions on one thread: the node threads share the cores."""

import subprocess
import sys

PROBE = "import cv2; from streamreen import default_registry; default_registry(); print(cv2.getNumThreads())"


def run_probe(env_extra: dict[str, str]) -> str:
    import os

    env = {k: v for k, v in os.environ.items() if k != "OPENCV_FOR_THREADS_NUM"} | env_extra
    return subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True).stdout.strip()


def test_loading_the_plugin_leaves_opencv_one_thread():
    assert run_probe({}) == "1"


def test_opencv_for_threads_num_still_chooses():
    assert run_probe({"OPENCV_FOR_THREADS_NUM": "2"}) == "2"
