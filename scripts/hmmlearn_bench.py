#!/usr/bin/env python3
"""hmmlearn side of gaitkeeper's side-by-side HMM benchmark (run by `cargo bench --bench hmm_vs_hmmlearn`).

Reads the JSON data file written by the Rust bench (sequences, a start model, planted models, 1000
diagonal and full models, and the data sets of the whole-fit rows), times hmmlearn 0.3.3
single-threaded on the same work, and prints one JSON object of median times in seconds on stdout.
"""
import json
import os
import sys
import time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import numpy as np  # noqa: E402
import hmmlearn  # noqa: E402
from hmmlearn import hmm  # noqa: E402


def median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def build(p, kind, **kw):
    m = hmm.GaussianHMM(n_components=len(p["startprob"]), covariance_type=kind, init_params="", **kw)
    m.n_features = len(p["means"][0])
    m.startprob_ = np.array(p["startprob"])
    m.transmat_ = np.array(p["transmat"])
    m.means_ = np.array(p["means"])
    c = np.array(p["covars"])
    m.covars_ = c if kind == "full" else c
    return m


def main():
    with open(sys.argv[1]) as f:
        data = json.load(f)
    repeats = int(data.get("repeats", 5))
    seqs = [np.array(s) for s in data["sequences"]]
    X = np.concatenate(seqs)
    lengths = [len(s) for s in seqs]
    fixed_iters = int(data["fixed_iterations"])
    out = {"hmmlearn_version": hmmlearn.__version__}
    for name, fit_set in data["fit_sets"].items():
        fx = np.concatenate([np.array(s) for s in fit_set])
        flengths = [len(s) for s in fit_set]
        for kind in ("diag", "full"):
            # The whole fit with hmmlearn's defaults (its k-means init, n_iter 10, tol 1e-2) ...
            def default_fit():
                m = hmm.GaussianHMM(n_components=4, covariance_type=kind)
                m.fit(fx, flengths)
                return m.monitor_.iter

            t, iters = median_time(default_fit, repeats)
            out[f"default_fit_{name}_{kind}_s"] = t
            out[f"default_fit_{name}_{kind}_iterations"] = int(iters)

            # ... and a fixed amount of work: its k-means init, then exactly `fixed_iters` EM steps.
            def fixed_fit():
                m = hmm.GaussianHMM(n_components=4, covariance_type=kind, n_iter=fixed_iters, tol=-np.inf)
                m.fit(fx, flengths)
                return m.monitor_.iter

            t, iters = median_time(fixed_fit, repeats)
            out[f"fixed_fit_{name}_{kind}_s"] = t
            out[f"fixed_fit_{name}_{kind}_iterations"] = int(iters)
    for kind in ("diag", "full"):

        # Per EM iteration from identical start parameters, a fixed number of iterations.
        def fixed_fit():
            m = build(data[f"start_{kind}"], kind, n_iter=fixed_iters, tol=-np.inf, params="stmc",
                      implementation="scaling")
            m.fit(X, lengths)
            return m.monitor_.iter

        t, iters = median_time(fixed_fit, repeats)
        out[f"em_iteration_{kind}_s"] = t / max(int(iters), 1)
        planted = build(data[f"planted_{kind}"], kind)
        x0 = seqs[0]
        out[f"score_{kind}_s"] = median_time(lambda: planted.score(x0), repeats)[0]
        out[f"viterbi_{kind}_s"] = median_time(lambda: planted.decode(x0, algorithm="viterbi"), repeats)[0]
        out[f"sample_{kind}_s"] = median_time(lambda: planted.sample(len(x0), random_state=0), repeats)[0]
        many = [build(p, kind) for p in data[f"many_{kind}"]]
        out[f"score_many_{kind}_s"] = median_time(lambda: [m.score(x0) for m in many], max(1, repeats // 2))[0]
        out[f"score_many_{kind}_models"] = len(many)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
