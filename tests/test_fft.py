"""Tests of spectralcell.fft.FFTEngine against numpy.fft (the reference).

numpy's ``rfft2``/``irfft2`` define the convention the engine promises; the
pyfftw and scipy back ends must agree with them to round-off for every shape,
batch and thread count used here.
"""

import threading

import numpy as np
import pytest

import spectralcell.fft as sfft
from spectralcell.fft import FFTEngine

BACKENDS = sfft.available_backends()
SHAPES = [(48, 80), (64, 64), (80, 48), (36, 45)]  # odd nx: FFTEngine allows it, Grid does not
BATCHES = [(), (3,), (2, 3)]
RTOL = 1e-12

needs_pyfftw = pytest.mark.skipif(not sfft.HAVE_PYFFTW, reason="pyfftw not importable")


def rel_err(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def random_field(shape, seed=0):
    return np.random.default_rng(seed).standard_normal(shape)


def random_spectrum(shape, seed=1):
    """rfft2 coefficients of a random real field (Hermitian-consistent)."""
    return np.fft.rfft2(random_field(shape, seed))


def test_both_back_ends_are_available_here():
    # The environment has pyfftw; if it silently stopped importing, the
    # pyfftw tests below would all be skipped without anyone noticing.
    assert sfft.HAVE_PYFFTW
    assert BACKENDS == ("pyfftw", "scipy")


# -- agreement with numpy ----------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("batch", BATCHES)
def test_forward_matches_numpy(backend, shape, batch):
    engine = FFTEngine(shape, backend=backend)
    a = random_field(batch + shape, seed=hash((shape, batch)) % 2**32)
    a_hat = engine.forward(a)
    assert a_hat.shape == batch + (shape[0], shape[1] // 2 + 1)
    assert a_hat.dtype == np.complex128
    assert rel_err(a_hat, np.fft.rfft2(a)) < RTOL


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("batch", BATCHES)
def test_inverse_matches_numpy(backend, shape, batch):
    engine = FFTEngine(shape, backend=backend)
    a_hat = random_spectrum(batch + shape, seed=7)
    a = engine.inverse(a_hat)
    assert a.shape == batch + shape
    assert a.dtype == np.float64
    assert rel_err(a, np.fft.irfft2(a_hat, s=shape)) < RTOL


@pytest.mark.parametrize("backend", BACKENDS)
def test_batched_transform_equals_per_slice_transform(backend):
    shape = (48, 80)
    engine = FFTEngine(shape, backend=backend)
    stack = random_field((3,) + shape, seed=3)
    batched = engine.forward(stack)
    for k in range(3):
        assert rel_err(batched[k], engine.forward(stack[k])) < RTOL
    back = engine.inverse(batched)
    for k in range(3):
        assert rel_err(back[k], engine.inverse(batched[k])) < RTOL


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", [(48, 80), (64, 64)])
def test_round_trip(backend, shape):
    engine = FFTEngine(shape, backend=backend)
    for batch in [(), (3,)]:
        a = random_field(batch + shape, seed=11)
        assert rel_err(engine.inverse(engine.forward(a)), a) < RTOL


@pytest.mark.parametrize("backend", BACKENDS)
def test_accepts_non_contiguous_and_non_float64_input(backend):
    shape = (48, 80)
    engine = FFTEngine(shape, backend=backend)
    big = random_field((96, 160), seed=5)
    strided = big[::2, ::2]  # non-contiguous view
    assert rel_err(engine.forward(strided), np.fft.rfft2(strided)) < RTOL
    fortran = np.asfortranarray(big[:48, :80])
    assert rel_err(engine.forward(fortran), np.fft.rfft2(fortran)) < RTOL
    single = big[:48, :80].astype(np.float32)
    assert rel_err(engine.forward(single), np.fft.rfft2(single.astype(np.float64))) < RTOL
    spec = random_spectrum((48, 160), seed=6)[:, ::2]  # strided spectrum (48, 41)
    assert rel_err(engine.inverse(spec), np.fft.irfft2(spec, s=shape)) < RTOL


@pytest.mark.parametrize("backend", BACKENDS)
def test_shape_mismatch_is_rejected(backend):
    engine = FFTEngine((48, 80), backend=backend)
    with pytest.raises(ValueError):
        engine.forward(np.zeros((80, 48)))
    with pytest.raises(ValueError):
        engine.inverse(np.zeros((48, 80), dtype=complex))  # real-space shape, not spectral


# -- the caller's arrays are never touched -----------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("batch", [(), (3,)])
def test_inputs_are_not_modified(backend, batch):
    shape = (48, 80)
    engine = FFTEngine(shape, backend=backend)
    a = random_field(batch + shape, seed=21)
    a_copy = a.copy()
    engine.forward(a)
    np.testing.assert_array_equal(a, a_copy)
    # c2r transforms destroy their input in FFTW: the engine must protect it.
    a_hat = random_spectrum(batch + shape, seed=22)
    a_hat_copy = a_hat.copy()
    engine.inverse(a_hat)
    engine.inverse(a_hat)
    np.testing.assert_array_equal(a_hat, a_hat_copy)


@pytest.mark.parametrize("backend", BACKENDS)
def test_read_only_inputs_work(backend):
    shape = (48, 80)
    engine = FFTEngine(shape, backend=backend)
    a = random_field(shape, seed=23)
    a.setflags(write=False)
    a_hat = engine.forward(a)
    a_hat.setflags(write=False)
    assert rel_err(engine.inverse(a_hat), a) < RTOL


# -- returned arrays are independent ------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_results_are_independent_arrays(backend):
    shape = (48, 80)
    engine = FFTEngine(shape, backend=backend)
    a, b = random_field(shape, seed=31), random_field(shape, seed=32)
    a_hat = engine.forward(a)
    a_hat_ref = a_hat.copy()
    b_hat = engine.forward(b)  # a second call must not overwrite the first result
    np.testing.assert_array_equal(a_hat, a_hat_ref)
    assert not np.shares_memory(a_hat, b_hat)
    b_hat[...] = 0.0
    np.testing.assert_array_equal(a_hat, a_hat_ref)
    assert rel_err(engine.forward(b), np.fft.rfft2(b)) < RTOL  # no internal buffer was exposed

    x = engine.inverse(a_hat)
    x_ref = x.copy()
    y = engine.inverse(b_hat + 1.0)
    np.testing.assert_array_equal(x, x_ref)
    assert not np.shares_memory(x, y)
    y[...] = 123.0
    np.testing.assert_array_equal(x, x_ref)
    assert rel_err(engine.inverse(a_hat), a) < RTOL


@needs_pyfftw
def test_two_engines_of_one_shape_do_not_share_results():
    shape = (48, 80)
    e1, e2 = FFTEngine(shape, backend="pyfftw"), FFTEngine(shape, backend="pyfftw")
    a, b = random_field(shape, seed=41), random_field(shape, seed=42)
    a_hat = e1.forward(a)
    b_hat = e2.forward(b)
    assert not np.shares_memory(a_hat, b_hat)
    assert rel_err(a_hat, np.fft.rfft2(a)) < RTOL


@needs_pyfftw
def test_concurrent_engines_of_one_shape_give_correct_results():
    # Engines of one shape share a cached plan and its buffers; transforms run
    # with the GIL released, so unsynchronised use from threads mixes inputs.
    shape = (128, 128)
    engines = [FFTEngine(shape, backend="pyfftw") for _ in range(4)]
    fields = [random_field(shape, seed=50 + k) for k in range(4)]
    spectra = [np.fft.rfft2(f) for f in fields]
    failures = []

    def work(k):
        for _ in range(60):
            if rel_err(engines[k].forward(fields[k]), spectra[k]) > RTOL:
                failures.append(("forward", k))
            if rel_err(engines[k].inverse(spectra[k]), fields[k]) > RTOL:
                failures.append(("inverse", k))

    workers = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert not failures, f"{len(failures)} wrong results, e.g. {failures[:3]}"


# -- threads -------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("batch", [(), (3,)])
def test_two_threads_give_the_same_result(backend, batch):
    shape = (64, 64)
    # FFTW_ESTIMATE: measuring a two-thread plan costs seconds on a small machine
    one = FFTEngine(shape, backend, threads=1)
    two = FFTEngine(shape, backend, threads=2, planner_effort="FFTW_ESTIMATE")
    assert two.threads == 2
    a = random_field(batch + shape, seed=61)
    a_hat = one.forward(a)
    assert rel_err(two.forward(a), a_hat) < RTOL
    assert rel_err(two.inverse(a_hat), one.inverse(a_hat)) < RTOL
    assert rel_err(two.forward(a), np.fft.rfft2(a)) < RTOL


def test_numpy_integer_threads_accepted():
    assert FFTEngine((16, 16), backend="scipy", threads=np.int64(2)).threads == 2


@pytest.mark.parametrize("backend", BACKENDS)
def test_inverse_without_normalisation(backend):
    """normalise=False returns ny·nx times the normalised inverse, so callers
    can fold 1/N (``inverse_scale``) into coefficients they compute anyway."""
    shape = (24, 40)
    engine = FFTEngine(shape, backend=backend)
    assert engine.inverse_scale == 1.0 / (24 * 40)
    a_hat = engine.forward(random_field(shape, seed=5))
    scaled = engine.inverse(a_hat * engine.inverse_scale, overwrite_input=True, normalise=False)
    assert rel_err(scaled, engine.inverse(a_hat)) < RTOL
    assert rel_err(engine.inverse(a_hat, normalise=False), 24 * 40 * engine.inverse(a_hat)) < RTOL


@pytest.mark.parametrize("backend", BACKENDS)
def test_transforms_of_fields_made_one_at_a_time(backend):
    """inverse_each / forward_each equal the batch transforms of the fields
    that ``fill`` writes (inverse_each unnormalised, by its contract)."""
    shape = (24, 40)
    engine = FFTEngine(shape, backend=backend)
    fields = random_field((3,) + shape, seed=9)
    spectra = engine.forward(fields)
    calls = []

    def fill_spectral(i, out):
        calls.append(i)
        out[...] = spectra[i] * engine.inverse_scale

    back = engine.inverse_each(3, fill_spectral)
    assert calls == [0, 1, 2]
    assert rel_err(back, fields) < RTOL

    def fill_real(i, out):
        out[...] = fields[i]

    assert rel_err(engine.forward_each(3, fill_real), spectra) < RTOL


# -- plan cache and wisdom -----------------------------------------------------
@needs_pyfftw
def test_second_engine_reuses_cached_plans():
    shape = (40, 56)  # used by no other test
    a = random_field(shape, seed=71)
    before = len(sfft._plan_cache)
    first = FFTEngine(shape, backend="pyfftw")
    first.inverse(first.forward(a))
    after_first = len(sfft._plan_cache)
    assert after_first == before + 2  # one forward and one inverse plan
    plans = dict(sfft._plan_cache)

    second = FFTEngine(shape, backend="pyfftw")
    assert rel_err(second.inverse(second.forward(a)), a) < RTOL
    assert len(sfft._plan_cache) == after_first
    for key, plan in sfft._plan_cache.items():
        assert plans[key] is plan

    # a batch loops over the one-field plan: no new plan
    stacked = second.forward(np.stack([a, 2 * a]))
    assert len(sfft._plan_cache) == after_first
    assert rel_err(stacked[1], 2 * second.forward(a)) < RTOL


def test_scipy_back_end_does_not_plan():
    before = len(sfft._plan_cache)
    engine = FFTEngine((40, 72), backend="scipy")
    engine.inverse(engine.forward(random_field((40, 72))))
    assert len(sfft._plan_cache) == before


@needs_pyfftw
def test_wisdom_round_trip():
    import pyfftw

    FFTEngine((48, 80), backend="pyfftw").forward(random_field((48, 80)))
    wisdom = sfft.export_wisdom()
    assert isinstance(wisdom, tuple) and len(wisdom) == 3
    assert all(isinstance(w, bytes) for w in wisdom)
    assert len(wisdom[0]) > 0  # double-precision wisdom was accumulated
    pyfftw.forget_wisdom()
    try:
        assert sfft.export_wisdom() != wisdom
    finally:
        assert sfft.import_wisdom(wisdom) is True
    # FFTW may re-export the same wisdom in another order
    restored = sfft.export_wisdom()
    for before, after in zip(wisdom, restored):
        assert set(before.splitlines()) <= set(after.splitlines())


def test_wisdom_without_pyfftw(monkeypatch):
    monkeypatch.setattr(sfft, "HAVE_PYFFTW", False)
    assert sfft.export_wisdom() is None
    assert sfft.import_wisdom(None) is False
    assert sfft.import_wisdom((b"", b"", b"")) is False
    assert sfft.available_backends() == ("scipy",)


# -- back-end selection --------------------------------------------------------
@needs_pyfftw
def test_auto_picks_pyfftw_when_available():
    assert FFTEngine((16, 16)).backend == "pyfftw"
    assert FFTEngine((16, 16), backend="auto").backend == "pyfftw"
    assert "pyfftw" in repr(FFTEngine((16, 16)))


def test_auto_falls_back_to_scipy_without_pyfftw(monkeypatch):
    monkeypatch.setattr(sfft, "HAVE_PYFFTW", False)
    before = len(sfft._plan_cache)
    engine = FFTEngine((48, 80), backend="auto")
    assert engine.backend == "scipy"
    a = random_field((3, 48, 80), seed=81)
    a_hat = engine.forward(a)
    assert rel_err(a_hat, np.fft.rfft2(a)) < RTOL
    assert rel_err(engine.inverse(a_hat), a) < RTOL
    assert len(sfft._plan_cache) == before  # pyfftw was not touched
    with pytest.raises(ValueError, match="pyfftw"):
        FFTEngine((48, 80), backend="pyfftw")


def test_spectral_shape_attributes():
    engine = FFTEngine((48, 80), backend="scipy")
    assert engine.shape == (48, 80)
    assert engine.spectral_shape == (48, 41)
    assert FFTEngine(np.array([48, 80]), backend="scipy").shape == (48, 80)
    assert FFTEngine((np.int64(48), 80), backend="scipy").shape == (48, 80)


# -- argument validation -------------------------------------------------------
@pytest.mark.parametrize("shape", [(48,), (8, 8, 8), (1, 8), (8, 0), (8, -4), (48.5, 80),
                                   5, None, "ab", (8, "x")])
def test_bad_shape(shape):
    with pytest.raises(ValueError, match="shape"):
        FFTEngine(shape, backend="scipy")


@pytest.mark.parametrize("backend", ["numpy", "FFTW", "", None, "Scipy"])
def test_bad_backend(backend):
    with pytest.raises(ValueError, match="backend"):
        FFTEngine((16, 16), backend=backend)


@pytest.mark.parametrize("threads", [0, -1, 1.0, 2.5, True, "2", None])
def test_bad_threads(threads):
    with pytest.raises(ValueError, match="threads"):
        FFTEngine((16, 16), backend="scipy", threads=threads)


@pytest.mark.parametrize("effort", ["MEASURE", "fftw_measure", "", None])
def test_bad_planner_effort(effort):
    with pytest.raises(ValueError, match="planner_effort"):
        FFTEngine((16, 16), backend="scipy", planner_effort=effort)


@needs_pyfftw
@pytest.mark.parametrize("effort", sfft.PLANNER_EFFORTS[:2])
def test_planner_efforts_agree(effort):
    engine = FFTEngine((48, 80), backend="pyfftw", planner_effort=effort)
    a = random_field((48, 80), seed=91)
    assert rel_err(engine.forward(a), np.fft.rfft2(a)) < RTOL


@needs_pyfftw
def test_wisdom_file_is_shared_by_processes(tmp_path, monkeypatch):
    """Plans made in one process are saved to the wisdom file and reused by
    the next, whose transforms then agree to the last bit."""
    import subprocess
    import sys

    wisdom = tmp_path / "wisdom"
    monkeypatch.setenv("SPECTRALCELL_FFTW_WISDOM", str(wisdom))
    assert sfft.wisdom_path() == wisdom
    script = ("import numpy as np, sys; from spectralcell.fft import FFTEngine;"
              "a = np.random.default_rng(1).standard_normal((3, 60, 84));"
              "e = FFTEngine((60, 84)); b = e.inverse(e.forward(a) * 1.5);"
              "np.save(sys.argv[1], b)")
    for name in ("first.npy", "second.npy"):
        subprocess.run([sys.executable, "-c", script, str(tmp_path / name)], check=True)
        assert wisdom.exists()
    first, second = np.load(tmp_path / "first.npy"), np.load(tmp_path / "second.npy")
    assert np.array_equal(first, second)
    monkeypatch.setenv("SPECTRALCELL_FFTW_WISDOM", "off")
    assert sfft.wisdom_path() is None


@pytest.mark.parametrize("backend", BACKENDS)
def test_engine_counts_its_transforms(backend):
    """Transforms of single 2D fields: a batch of m counts m, the one-at-a-time
    transforms count their ``count``; a failed call counts nothing."""
    engine = FFTEngine((32, 48), backend=backend)
    assert engine.counts() == (0, 0) and engine.transform_count == 0
    spectrum = engine.forward(random_field((2, 3, 32, 48)))
    assert engine.counts() == (6, 0)
    engine.inverse(spectrum[0])
    engine.inverse(spectrum[0, 0], overwrite_input=True, normalise=False)
    assert engine.counts() == (6, 4)

    def fill_real(i, buffer):
        buffer[...] = i

    def fill_spectral(i, buffer):
        buffer[...] = spectrum[0, i]

    engine.forward_each(3, fill_real)
    engine.inverse_each(2, fill_spectral)
    assert engine.counts() == (9, 6) and engine.transform_count == 15
    with pytest.raises(ValueError):
        engine.forward(np.zeros((31, 48)))
    assert engine.counts() == (9, 6)
    engine.reset_counts()
    assert engine.counts() == (0, 0)
    engine.forward(np.zeros((32, 48)))
    assert engine.counts() == (1, 0)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("shape", [(64, 64), (48, 80), (36, 45)])
def test_column_transforms_match_numpy(backend, shape):
    # the transforms along z of the axisymmetric preconditioner: numpy's
    # rfft along axis 1 of a stack, and back (on a padded buffer with pyfftw)
    columns = sfft.ColumnTransforms(FFTEngine(shape, backend=backend), 2)
    stack = random_field((2,) + shape, seed=5)
    kept = stack.copy()
    spectrum = columns.forward(stack)
    assert spectrum.shape == (2, shape[0] // 2 + 1, shape[1])
    assert rel_err(spectrum, np.fft.rfft(stack, axis=1)) < RTOL
    np.testing.assert_array_equal(stack, kept)
    spectrum *= 2.0  # the caller works on the buffer in place
    back = columns.inverse()
    assert rel_err(back, 2.0 * stack) < RTOL
    assert not np.shares_memory(back, columns.forward(stack))
    with pytest.raises(ValueError, match="stack shape"):
        columns.forward(stack[:1])
