"""erl_lite/threads.py: importing the package caps numpy's BLAS at one thread, unless the user chose."""
import json
import os
import subprocess
import sys

PROBE = ("import json, os, torch, erl_lite; from threadpoolctl import threadpool_info; "
         "print(json.dumps([os.environ.get('OPENBLAS_NUM_THREADS'), "
         "[i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'], torch.get_num_threads()]))")


def probe(**env):
    clean = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                               "ERL_LITE_THREADS")}
    out = subprocess.run([sys.executable, "-c", PROBE], env={**clean, **env}, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_sets_one_blas_and_one_torch_thread_here_and_blas_for_child_processes():
    var, threads, torch_threads = probe()
    assert var == "1" and threads and all(t == 1 for t in threads)
    assert torch_threads == 1


def test_a_users_own_setting_is_kept():
    var, threads, torch_threads = probe(OPENBLAS_NUM_THREADS="2")
    assert var == "2" and all(t == 2 for t in threads)
    clean = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                                               "ERL_LITE_THREADS")}
    default = subprocess.run([sys.executable, "-c", "import torch; print(torch.get_num_threads())"],
                             env=clean, capture_output=True, text=True, check=True).stdout.split()[-1]
    assert torch_threads == int(default)  # torch's default, untouched
    assert probe(OMP_NUM_THREADS="2")[2] == 2


def test_a_process_started_by_the_package_caps_itself_too():
    # a notebook kernel started by pytest, which imported erl_lite, inherits the variables it set
    var, threads, torch_threads = probe(OPENBLAS_NUM_THREADS="1", ERL_LITE_THREADS="1")
    assert var == "1" and all(t == 1 for t in threads) and torch_threads == 1
