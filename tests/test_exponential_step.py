"""The exponential Co-Simulation step (fmus/runtime/exponential/exponential_step.c): its matrices
against scipy.linalg.expm on a small known linear system, and the prototype's step linearising
again when a tunable parameter changes.

The C's ``mvp_etd_matrices`` is compiled alone (``-DMVP_ETD_MATRICES_ONLY``) and called through
ctypes. The reference: the top block row of expm of the augmented matrix
[[A h, I h, 0], [0, 0, I h], [0, 0, 0]] is [Phi, Gamma1, Gamma2] (Van Loan 1978). The system is
two masses on springs behind a 10 kHz second-order sensor, its states in badly mixed units
(micrometres beside kilometres per second squared: entries of 4e9 beside 0.02), as the
prototype's are, so the balancing matters; the comparison is made back in SI units, to 3e-12 of
each matrix's largest entry (measured: 1.3e-12 at most, mostly the reference's own error).
"""
import ctypes
import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg

from mvp.paths import FMUS_DIR

SOURCE = FMUS_DIR / "runtime" / "exponential" / "exponential_step.c"


@pytest.fixture(scope="module")
def matrices(tmp_path_factory):
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (cc) on the PATH")
    lib = tmp_path_factory.mktemp("etd") / "libetd.so"
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-DMVP_ETD_MATRICES_ONLY", "-DMVP_ETD_API=", str(SOURCE),
                    "-o", str(lib), "-lm"], check=True)
    etd = ctypes.CDLL(str(lib))
    etd.mvp_etd_matrices.restype = ctypes.c_int
    etd.mvp_etd_matrices.argtypes = [ctypes.c_size_t, ctypes.c_void_p, ctypes.c_double] + [ctypes.c_void_p] * 4

    def call(a, h):
        n = len(a)
        a = np.ascontiguousarray(a, dtype=float)
        out = [np.zeros((n, n)) for _ in range(3)]
        work = np.zeros(4 * n * n + n)
        status = etd.mvp_etd_matrices(n, a.ctypes.data, h, *(m.ctypes.data for m in out), work.ctypes.data)
        return status, out
    return call


def _known_system():
    """Two masses on springs (k1 to ground, k2 between; light damping), mass 2's acceleration
    through a 10 kHz, zeta 0.02 sensor. States x1, x2, v1, v2, s, s'."""
    m1, m2, k1, k2, c = 1.0, 0.5, 4e4, 2e4, 5.0
    ws, zs = 2 * np.pi * 1e4, 0.02
    A = np.zeros((6, 6))
    A[0, 2] = A[1, 3] = 1.0
    A[2, :4] = [-(k1 + k2) / m1, k2 / m1, -2 * c / m1, c / m1]
    A[3, :4] = [k2 / m2, -k2 / m2, c / m2, -c / m2]
    A[4, 5] = 1.0
    A[5, :] = ws ** 2 * A[3, :] + np.array([0, 0, 0, 0, -ws ** 2, -2 * zs * ws])
    # the sensor's equation s'' = ws^2 (a2 - s) - 2 zs ws s' reads a2 from row 3
    return A


def _reference(A, h):
    # expm of the augmented matrix of the balanced system (unbalanced, scipy's expm of this
    # system is off by 2e-11 of the largest entry, balanced by at most 1.2e-12: measured against
    # the same series and doublings in numpy's extended precision, which the C meets to 4e-13)
    n = len(A)
    balanced, T = scipy.linalg.matrix_balance(A, permute=False)
    d = np.diag(T)
    big = np.zeros((3 * n, 3 * n))
    big[:n, :n] = balanced * h
    big[:n, n:2 * n] = np.eye(n) * h
    big[n:2 * n, 2 * n:] = np.eye(n) * h
    top = scipy.linalg.expm(big)[:n]
    return [top[:, k * n:(k + 1) * n] * d[:, None] / d[None, :] for k in range(3)]


@pytest.mark.parametrize("h", [1e-7, 1e-4, 1e-2])
def test_phi_and_gammas_match_expm_in_mixed_units(matrices, h):
    # from no squaring (|A h| < 1/2 at 0.1 us) to twenty
    A = _known_system()
    S = np.diag([1e6, 1e6, 1.0, 1.0, 1e-3, 1e-3])       # positions in um, the sensor's states in km/s2
    status, got = matrices(S @ A @ np.linalg.inv(S), h)  # the system in those units
    assert status == 0
    for name, g, ref in zip(("Phi", "Gamma1", "Gamma2"), got, _reference(A, h)):
        back = np.linalg.inv(S) @ g @ S                  # back in SI units
        np.testing.assert_allclose(back, ref, rtol=0, atol=3e-12 * np.abs(ref).max(), err_msg=f"{name} at h = {h}")


def test_the_doubling_keeps_the_exact_zeros(matrices):
    # A block triangular system (the sensor reads the masses, never the reverse): the Gammas'
    # upper right block stays exactly zero, which the step's sparse products rely on
    A = _known_system()
    status, (phi, g1, g2) = matrices(A, 1e-4)
    assert status == 0
    for m in (phi, g1, g2):
        assert not m[:4, 4:].any()
        assert m[4:, :4].any()


def test_a_non_finite_system_is_refused(matrices):
    A = _known_system()
    A[2, 2] = np.inf
    status, _ = matrices(A, 1e-4)
    assert status == -1


def _forces(n, seed=4):
    t = 1e-4 * np.arange(n)
    rng = np.random.default_rng(seed)
    return 0.01 * (np.outer(np.sin(2 * np.pi * 50 * t), rng.normal(size=6))
                   + np.outer(np.sin(2 * np.pi * 80 * t), rng.normal(size=6)))


def test_a_tunable_parameter_set_in_step_mode_relinearises(prototype_fmu):
    # The prototype's current loop at 1 kHz instead of 2 kHz, set after initialization (a tunable
    # parameter) or before it: the step linearises again at the next step, so both runs are the
    # same rig (measured: the same bits). Kept on the 2 kHz loop's A, the explicit part carries a
    # stiff 6e3 1/s difference: with the relinearisation taken out the runs part by 2.5 % of the peak.
    from mvp.cosim.openloop import Plant
    forces = _forces(300)
    with Plant(prototype_fmu, currentLoopBandwidth=1000.0) as before:
        expected = before.run(forces, 1e-4)
    with Plant(prototype_fmu) as after:
        after.instance.set_reals({"currentLoopBandwidth": 1000.0}, 0.0)
        got = after.run(forces, 1e-4)
    for a, b in ((got.platform_accel, expected.platform_accel), (got.sensor_accel, expected.sensor_accel)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
