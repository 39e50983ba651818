"""The memory estimate before a solve, the refusal when it does not fit, and its opt-out."""

import json
import logging
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _cases import RIG_BEARING, STATIC_OPERATING, mesh_table

import ehdfem as ef
from ehdfem.cases.kinds import parse_case
from ehdfem.cases.schema import CaseError
from ehdfem.cli import main
from ehdfem.linalg import memory
from ehdfem.linalg.settings import DirectSettings, MemorySettings, SolverSettings

ROOT = Path(__file__).resolve().parents[1]

GEOM = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
OIL = ef.Lubricant.newtonian(viscosity=8e-3)
POSITION = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60)

#: a child process that solves one film and prints its peak resident memory (VmHWM) above
#: the resident memory before the mesh is built (the interpreter and the libraries, imported
#: first with every module the solve loads: not part of the estimate). Not ru_maxrss: it
#: survives exec, so a child of a big pytest worker reports the worker's peak (measured
#: 489 MB for a 81 MB solve)
PEAK_SCRIPT = """
import json, sys
import numpy as np, scipy.sparse.linalg, pyamg
import ehdfem as ef
from ehdfem.linalg import amg, solvers, ordering
nc, na, solver = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=8e-3)
tiny = ef.film_mesh(geom, 24, 6)  # loads the lazily imported parts of the solve
ef.solve_film(tiny, geom, oil, eccentricity=(0, 1e-5), speed=300.0, linear_solver=solver)
def status(key):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(key + ":"))
base = status("VmRSS")
mesh = ef.film_mesh(geom, nc, na)
est = mesh.memory_estimate(solver)
ef.solve_film(mesh, geom, oil, eccentricity=(0, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60,
              linear_solver=solver)
peak = status("VmHWM") - base
print(json.dumps({"nodes": mesh.n_dofs, "estimate": est.total, "peak": peak}))
"""


def _peak(nc, na, solver):
    proc = subprocess.run([sys.executable, "-c", PEAK_SCRIPT, str(nc), str(na), solver],
                          capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1",
                               "OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads VmRSS of /proc")
@pytest.mark.parametrize("nc, na, solver", [(240, 60, "direct"), (360, 80, "direct"),
                                            (360, 80, "amg")])
def test_estimate_within_a_factor_2_of_the_measured_peak(nc, na, solver):
    r = _peak(nc, na, solver)
    ratio = r["estimate"] / r["peak"]
    # the band: the constants are fitted to these films' peaks to about 20 % (measured
    # ratios 1.0 to 1.2 from 1.5e4 nodes, docs/performance.md); the resident peak moves with the allocator
    # (freed pages kept or returned) and the page granularity by some 10 %; a factor 2 is
    # what the refusal can live with (it refuses at 80 % of the available memory)
    assert 0.5 < ratio < 2.0, r


def test_lu_fill_follows_n_log_n_with_the_calibrated_constant(monkeypatch):
    """The factors' nonzeros of the Newton matrix in the nested-dissection order against
    the fill model ``n (FILL_CONSTANT log2 n - FILL_LINEAR)``: within 0.9 to 1.1 (the fit
    to 3.5e3 ... 4.6e5 free dofs gives 0.97 to 1.01; the band is the pivoting's, which
    moves the fill by a few % with the cavity)."""
    from ehdfem.linalg import solvers

    seen = []
    orig = solvers.factorize

    def spy(A, **kw):
        lu = orig(A, **kw)
        if kw.get("order") is not None:
            seen.append((A.shape[0], lu.nnz))
        return lu

    monkeypatch.setattr(solvers, "factorize", spy)
    superlu = SolverSettings(direct=DirectSettings(band_max_width=0))  # 120 x 30 is narrow
    for n in [(120, 30), (240, 60)]:
        mesh = ef.film_mesh(GEOM, *n)
        ef.solve_film(mesh, GEOM, OIL, nested=False, solver_settings=superlu, **POSITION)
        nfree, nnz = seen[-1]
        model = memory.lu_nonzeros(nfree)
        assert 0.9 < nnz / model < 1.1, (nfree, nnz, model)


def test_estimate_parts_and_scaling():
    e = ef.estimate_memory(100_000)
    assert e.total == pytest.approx(sum(e.parts.values()))
    assert e.amg == 0.0 and e.factorization > 0.0 and e.compliance == 0.0
    a = ef.estimate_memory(100_000, linear_solver="amg")
    assert a.factorization == 0.0 and a.amg > 0.0 and a.total < e.total
    # "auto" takes AMG from AMGSettings.min_dofs, as the solver does
    assert ef.estimate_memory(150_000, linear_solver="auto").amg == 0.0
    assert ef.estimate_memory(250_000, linear_solver="auto").factorization == 0.0
    # the film terms are linear, the fill n log n: twice the nodes, more than twice the bytes
    assert 2.0 < ef.estimate_memory(200_000).total / e.total < 2.2
    # a full compliance is dense: 5 n^2 doubles at its eigen-decomposition, plus 2 n m of modes
    c = ef.estimate_memory(4000, n_modes=40, dense_compliance=True)
    assert c.compliance == pytest.approx(5 * 8 * 4000**2 + 2 * 8 * 4000 * 40)
    assert memory.compliance_memory(4000, 40).compliance == c.compliance
    assert ef.estimate_memory(4000, n_shaft_dofs=62).shaft == pytest.approx(2 * 8 * 62**2)


def test_the_film_that_grew_to_10_6_GB_is_estimated_above_it():
    """Issue 24: a 1.99e6-node film grew to 10.6 GB in 3.5 min before it was stopped (not
    yet at its peak): the estimate of its direct solve must exceed that."""
    e = ef.estimate_memory(1_990_000)
    assert 10.6e9 < e.total < 2 * 10.6e9


@pytest.mark.parametrize("kw, name", [({"n_nodes": 0}, "n_nodes"), ({"n_nodes": 2.5}, "n_nodes"),
                                      ({"n_nodes": 10, "n_modes": -1}, "n_modes"),
                                      ({"n_nodes": 10, "linear_solver": "lu"}, "linear_solver"),
                                      ({"n_nodes": 10, "n_elements": True}, "n_elements")])
def test_bad_input_names_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        ef.estimate_memory(**kw)
    with pytest.raises(ValueError, match="fraction"):
        MemorySettings(fraction=0.0)
    with pytest.raises(ValueError, match="fraction"):
        MemorySettings(fraction=1.5)
    with pytest.raises(TypeError, match="check"):
        MemorySettings(check="no")


def test_available_memory_reads_meminfo_and_falls_back(tmp_path, monkeypatch):
    f = tmp_path / "meminfo"
    f.write_text("MemTotal:       16000000 kB\nMemFree:  100 kB\nMemAvailable:    8000000 kB\n")
    assert memory._meminfo(str(f)) == 8000000 * 1024
    assert memory._meminfo(str(tmp_path / "missing")) is None
    if Path("/proc/meminfo").exists():
        assert memory.available_memory() > 0
    monkeypatch.setattr(memory, "_meminfo", lambda: None)
    fallback = memory.available_memory()
    assert fallback is None or fallback > 0  # os.sysconf's free pages, where there are any

    def no_sysconf(name):
        raise ValueError(name)

    monkeypatch.setattr(memory.os, "sysconf", no_sysconf)
    assert memory.available_memory() is None
    # unknown: nothing is refused
    est = ef.estimate_memory(10**6)
    assert memory.check_memory(est) is est


def test_solve_film_refused_with_the_estimate(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 10**7)  # 10 MB
    mesh = ef.film_mesh(GEOM, 120, 30)
    with pytest.raises(ef.InsufficientMemoryError) as info:
        ef.solve_film(mesh, GEOM, OIL, **POSITION)
    err = info.value
    assert isinstance(err, MemoryError)
    assert err.available == 10**7 and err.fraction == 0.8
    assert err.estimate.n_nodes == mesh.n_dofs == 3720
    assert err.parts == err.estimate.parts and err.estimate.total > 0.8e7
    msg = str(err)
    assert "3720 film nodes" in msg
    assert f"{err.estimate.total / 1e9:.3g} GB" in msg and "0.01 GB available" in msg
    assert "coarser mesh" in msg and "linear_solver='amg'" in msg
    assert mesh._cache.p1 is None  # refused before the operators were assembled


def test_solve_reynolds_refused_and_the_opt_out(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 10**6)
    mesh = ef.rectangle_mesh(0.1, 0.05, 40, 20)
    with pytest.raises(ef.InsufficientMemoryError, match="861 film nodes"):
        ef.solve_reynolds(mesh, 1e-5, 1.0, 0.01, {"x0": 0.0, "x1": 0.0})
    off = SolverSettings(memory=MemorySettings(check=False))
    sol = ef.solve_reynolds(mesh, 1e-5, 1.0, 0.01, {"x0": 0.0, "x1": 0.0}, solver_settings=off)
    assert np.all(np.isfinite(sol.pressure))
    # a fraction that leaves room passes, and the mesh is checked once: later solves pass too
    mesh2 = ef.rectangle_mesh(0.1, 0.05, 40, 20)
    monkeypatch.setattr(memory, "available_memory", lambda: 10**9)
    ef.solve_reynolds(mesh2, 1e-5, 1.0, 0.01, {"x0": 0.0, "x1": 0.0})
    monkeypatch.setattr(memory, "available_memory", lambda: 10**6)
    ef.solve_reynolds(mesh2, 1e-5, 1.0, 0.01, {"x0": 0.0, "x1": 0.0})


def test_compliance_build_refused_before_the_housing_is_factorised(monkeypatch):
    from pathlib import Path

    from ehdfem.structure.compliance import compliance_matrix
    from ehdfem.structure.housing import ElasticMaterial, Support, load_housing

    meshes = Path(__file__).resolve().parents[1] / "meshes"
    ring = load_housing(meshes / "ring_coarse.msh", ElasticMaterial(210e9, 0.3),
                        supports=(Support("end_neg", "z"), Support("end_pos", "z")))

    def factorize(*args, **kwargs):
        raise AssertionError("factorised before the memory check")

    monkeypatch.setattr(type(ring), "factorize", factorize)
    mesh = ef.film_mesh(GEOM, 240, 60)  # 14 640 dofs on 260 bore nodes
    n_bore = ring.transfer(mesh).shape[1]
    # the dense film route: 5 n^2 doubles, 8.6 GB
    monkeypatch.setattr(memory, "available_memory", lambda: 10**9)
    with pytest.raises(ef.InsufficientMemoryError, match="housing compliance on 14640 film nodes"):
        compliance_matrix(ring, mesh, use_cache=False, route="film")
    # the factored bore route: 5 n n_bore + 5 n_bore^2 doubles, 0.15 GB, fits in 1 GB
    need = memory.compliance_memory(14640, n_bore=n_bore).compliance
    assert need == pytest.approx(5 * 8 * 14640 * n_bore + 5 * 8 * n_bore**2)
    monkeypatch.setattr(memory, "available_memory", lambda: int(need))
    with pytest.raises(ef.InsufficientMemoryError, match="housing compliance on 14640 film nodes"):
        compliance_matrix(ring, mesh, use_cache=False)


SMALL = """
[case]
kind = "static"
""" + RIG_BEARING + mesh_table(48, 12) + STATIC_OPERATING


def test_cli_refuses_with_exit_status_1_and_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(memory, "available_memory", lambda: 10**6)
    case = tmp_path / "small.toml"
    case.write_text(SMALL)
    status = main(["run", str(case), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 1
    line = err[-1]
    assert line.startswith(f"ehdfem: error: {case}: case 'small' on 624 film nodes needs about ")
    assert "GB available" in line and "memory_check = false" in line
    assert not (tmp_path / "out" / "summary.json").exists()
    # the opt-out in the case file: the same case runs
    case.write_text(SMALL.replace("n_axial = 12\n", "n_axial = 12\nmemory_check = false\n"))
    assert main(["run", str(case), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["case"]["mesh"][
        "memory_check"] is False


def test_case_memory_keys_are_validated():
    import tomllib

    data = tomllib.loads(SMALL.replace("n_axial = 12\n", "n_axial = 12\nmemory_fraction = 0\n"))
    with pytest.raises(CaseError, match="mesh.memory_fraction"):
        parse_case(data)
    data = tomllib.loads(SMALL.replace("n_axial = 12\n", 'n_axial = 12\nmemory_check = "no"\n'))
    with pytest.raises(CaseError, match="mesh.memory_check"):
        parse_case(data)
    case = parse_case(tomllib.loads(SMALL.replace("n_axial = 12\n", "n_axial = 12\nmemory_fraction = 0.5\n")))
    assert case.mesh.memory_settings() == MemorySettings(check=True, fraction=0.5)


def test_set_up_phases_are_logged(monkeypatch, caplog):
    monkeypatch.setattr(memory, "PHASE_LOG_MIN_SIZE", 0)
    with caplog.at_level(logging.INFO, logger="ehdfem"):
        mesh = ef.film_mesh(GEOM, 60, 16)
        mesh.ops  # noqa: B018 - the assembly is the phase
        mesh.elimination_order  # noqa: B018
    text = caplog.text
    assert "film mesh: 1020 nodes" in text and "done in" in text
    assert "film operators (P1 assembly): 1020 dofs" in text
    assert "nested-dissection order: 1020 dofs" in text


# --------------------------------------------------------------------------- allocator

_FAULTS = """
import resource, sys, threading, numpy as np
from ehdfem.linalg.memory import tune_allocator
if sys.argv[1] == "tuned":
    assert tune_allocator()

def loop():
    for _ in range(20):
        a = np.ones(8_000_000); a += 1.0; del a   # 64 MB, above glibc's largest dynamic
                                                 # mmap threshold (32 MiB)
a = np.ones(8_000_000); del a
faults = []
for where in ("main", "thread"):
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    if where == "main":
        loop()
    else:
        t = threading.Thread(target=loop); t.start(); t.join()
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
print(*faults)
"""


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's mallopt")
def test_tuned_allocator_reuses_the_freed_heap():
    """Twenty 64 MB temporaries, allocated and freed in turn, in the main thread and in
    another: with glibc's defaults each is a new mapping whose pages fault in again (about
    16 000 and 6 000 minor faults); tuned, the freed block is reused from the heap, in the
    thread too as it shares the one arena (measured 0 and 387; with the thresholds alone
    the thread's faults were 16 141). Asserted: under a fifth of the defaults' faults in
    each, which have at least 20."""
    faults = {}
    for mode in ("system", "tuned"):
        env = {k: v for k, v in os.environ.items() if k not in memory.ALLOCATOR_ENVIRON}
        out = subprocess.run([sys.executable, "-c", _FAULTS, mode], capture_output=True,
                             text=True, check=True, env=env)
        faults[mode] = [int(x) for x in out.stdout.split()[-2:]]
    for where in (0, 1):
        assert faults["system"][where] >= 20
        assert faults["tuned"][where] < 0.2 * faults["system"][where], faults


def test_tune_allocator_keeps_the_users_environment_and_checks_its_input(monkeypatch):
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    assert memory.tune_allocator() is False  # the user's setting stays
    for bad in (0, -5, 2**31, 1.5, True, "1"):
        with pytest.raises(ValueError, match="mmap_threshold must be an integer"):
            memory.tune_allocator(mmap_threshold=bad)
    with pytest.raises(ValueError, match="trim_threshold must be"):
        memory.tune_allocator(trim_threshold=-1)


@pytest.mark.parametrize("flag, calls", [([], 1), (["--allocator", "system"], 0)])
def test_run_tunes_the_allocator_unless_told_not_to(tmp_path, monkeypatch, flag, calls):
    import ehdfem.cli as cli

    seen = []
    monkeypatch.setattr(cli, "tune_allocator", lambda: seen.append(1) or True)
    monkeypatch.setattr(cli, "run_case", lambda *a, **k: {})
    monkeypatch.setattr(cli, "format_table", lambda *a, **k: "")
    case = Path(__file__).resolve().parents[1] / "studies" / "testrig" / "static.toml"
    assert main(["run", str(case), "--out", str(tmp_path / "o"), "--quiet", *flag]) == 0
    assert len(seen) == calls


@pytest.mark.parametrize("scheduler, calls", [("serial", 1), ("tcp://127.0.0.1:1", 0)])
def test_a_serial_sweep_tunes_the_allocator_of_its_process(tmp_path, monkeypatch, scheduler, calls):
    """``ehdfem sweep --scheduler serial`` runs its cases in the command's own process, which
    gets ``ehdfem run``'s allocator; with a scheduler the workers' environment does it."""
    import ehdfem.cli as cli

    class Result:
        failed = ()
        rows = ()

        @staticmethod
        def summary_line():
            return ""

    seen = []
    monkeypatch.setattr(cli, "tune_allocator", lambda: seen.append(1) or True)
    monkeypatch.setattr(cli, "sweep", lambda *a, **k: Result())
    case = Path(__file__).resolve().parents[1] / "studies" / "testrig" / "static.toml"
    argv = ["sweep", str(case), "-p", "speed=100", "--scheduler", scheduler, "--out", str(tmp_path / "s"),
            "--no-progress"]
    assert main(argv) == 0
    assert len(seen) == calls


def _rod_coarse():
    from ehdfem.structure.housing import ElasticMaterial, Support, load_housing

    steel = ElasticMaterial(210e9, 0.3)
    mats = {"rod": steel, "back": steel, "lining": ElasticMaterial(70e9, 0.33)}
    return load_housing(ROOT / "meshes" / "rod_coarse.msh", mats, supports=(Support("shank_end"),))


def test_housing_fill_model_against_the_factors_of_a_rod():
    """The housing fill model takes the top of the shipped meshes' fill (3.8 to 5.5 n^1.5
    measured, 5.5 in the model): on rod_coarse (3.8) it gives 1.44 times the nested
    dissection's fill and 1.36 times the trailing route's. Held to [1, 1.6]: below 1 the
    memory check would let a build through that does not fit; much above the spread of
    the meshes it would refuse builds that fit."""
    import scipy.sparse as sp

    from ehdfem.linalg.ordering import OrderedLU, nested_dissection

    rod = _rod_coarse()
    free = rod.free_dofs
    K = rod.stiffness[free][:, free].tocsr()
    coords = rod.doflocs[:, free // 3].T
    loaded = np.unique(sp.csr_matrix(rod.radial_operator())[:, free].indices)
    interior = np.setdiff1d(np.arange(free.size), loaded)
    trailing = np.concatenate([interior[nested_dissection(K[interior][:, interior], coords[interior])],
                               loaded])
    for order, b in [(nested_dissection(K, coords), 0), (trailing, loaded.size)]:
        lu = OrderedLU(K, order, diag_pivot_thresh=0.0).lu
        ratio = memory.housing_lu_nonzeros(free.size, b) / (lu.L.nnz + lu.U.nnz)
        assert 1.0 <= ratio <= 1.6, (b, ratio)
    with pytest.raises(ValueError, match="n_trailing"):
        memory.housing_lu_nonzeros(100, 101)
    with pytest.raises(ValueError, match="n_free_dofs"):
        memory.housing_memory(0)
    with pytest.raises(ValueError, match="n_columns"):
        memory.housing_memory(100, n_columns=-1)


def test_compliance_refused_for_the_housings_factors(tmp_path, monkeypatch):
    """A compliance whose matrices fit but whose housing factors do not is refused before
    the housing's assembly and factorisation, the factors named as the largest part; read
    from its cache, the same compliance needs no factors and is not refused."""
    import scipy.sparse as sp

    from ehdfem.structure import compliance

    mesh = ef.film_mesh(GEOM, 120, 30)
    built = compliance.compliance_matrix(_rod_coarse(), mesh, cache_dir=tmp_path)  # cached
    rod = _rod_coarse()  # a new one: its stiffness not assembled yet
    n_bore = rod.transfer(mesh).shape[1]
    loaded = np.unique(sp.csr_matrix(rod.radial_operator())[:, rod.free_dofs].indices).size
    matrices = memory.compliance_memory(mesh.n_dofs, n_bore=n_bore).total
    factors = memory.housing_memory(rod.free_dofs.size, loaded)
    assert factors > 2 * matrices  # the case this test is about

    def factorise(*args, **kwargs):
        raise AssertionError("factorised before the memory check")

    monkeypatch.setattr(compliance, "_trailing_compliance", factorise)
    # room for the matrices (at the 0.8 fraction) but not for the factors beside them
    monkeypatch.setattr(memory, "available_memory", lambda: int(2 * matrices / 0.8))
    with pytest.raises(ef.InsufficientMemoryError,
                       match="housing_factorization.*coarser housing mesh") as err:
        compliance.compliance_matrix(rod, mesh, use_cache=False)
    assert err.value.parts["housing_factorization"] == pytest.approx(factors)
    assert rod._stiffness._build is not None  # refused before the assembly too
    cached = compliance.compliance_matrix(rod, mesh, cache_dir=tmp_path)
    assert np.array_equal(cached.bore, built.bore)
