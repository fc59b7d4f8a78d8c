#!/usr/bin/env python3
"""Write golden-number fixtures from hmmlearn 0.3.3 for gaitkeeper's HMM engine.

For each covariance type (spherical, diag, full) it fixes parameters (3 states, 5 features), samples
2 sequences of 50 frames, and records: total and per-sequence score, per-frame emission log
densities, Viterbi path and log probability, posteriors, and the parameters after one EM step from
the given ones with every prior neutral (plain maximum likelihood).

Usage: python3 scripts/hmmlearn_fixtures.py [OUTDIR]   (default tests/fixtures/hmmlearn)
"""
import json
import os
import sys

import numpy as np
import hmmlearn
from hmmlearn import hmm

N_STATES, N_FEATURES, N_SEQ, T = 3, 5, 2, 50


def params(kind, rng):
    startprob = np.array([0.5, 0.3, 0.2])
    transmat = np.array([[0.80, 0.15, 0.05], [0.10, 0.75, 0.15], [0.20, 0.05, 0.75]])
    means = rng.normal(0.0, 3.0, size=(N_STATES, N_FEATURES))
    if kind == "spherical":
        covars = np.array([0.5, 1.0, 1.5])
    elif kind == "diag":
        covars = rng.uniform(0.3, 2.0, size=(N_STATES, N_FEATURES))
    else:
        covars = []
        for _ in range(N_STATES):
            a = rng.normal(size=(N_FEATURES, N_FEATURES)) * 0.5
            covars.append(a @ a.T + 0.5 * np.eye(N_FEATURES))
        covars = np.array(covars)
    return startprob, transmat, means, covars


def make_model(kind, startprob, transmat, means, covars, n_iter=1):
    m = hmm.GaussianHMM(
        n_components=N_STATES,
        covariance_type=kind,
        n_iter=n_iter,
        init_params="",
        params="stmc",
        startprob_prior=1.0,
        transmat_prior=1.0,
        means_prior=0.0,
        means_weight=0.0,
        covars_prior=0.0,
        covars_weight=1.0,
        min_covar=0.0,
        implementation="log",
        tol=0.0,
    )
    m.n_features = N_FEATURES
    m.startprob_ = startprob
    m.transmat_ = transmat
    m.means_ = means
    m.covars_ = covars
    return m


def full_covars(model, kind):
    """Dense covariances; hmmlearn's `covars_` getter mis-shapes spherical covariances after an
    M-step (it tiles them to n_features columns), so read `_covars_` directly."""
    c = np.asarray(model._covars_)
    if kind == "spherical":
        c = c[:, 0] if c.ndim == 2 else c
        return [(v * np.eye(N_FEATURES)).tolist() for v in c]
    if kind == "diag":
        return [np.diag(v).tolist() for v in c]
    return c.tolist()


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join("tests", "fixtures", "hmmlearn")
    os.makedirs(out, exist_ok=True)
    for i, kind in enumerate(["spherical", "diag", "full"]):
        rng = np.random.default_rng(1234 + i)
        startprob, transmat, means, covars = params(kind, rng)
        model = make_model(kind, startprob, transmat, means, covars)
        seqs = [model.sample(T, random_state=100 * i + s)[0] for s in range(N_SEQ)]
        X = np.concatenate(seqs)
        lengths = [T] * N_SEQ
        per_seq = []
        for x in seqs:
            logprob, path = model.decode(x, algorithm="viterbi")
            per_seq.append(
                {
                    "score": float(model.score(x)),
                    "emission_log_densities": model._compute_log_likelihood(x).tolist(),
                    "viterbi_log_prob": float(logprob),
                    "viterbi_path": [int(s) for s in path],
                    "posteriors": model.predict_proba(x).tolist(),
                }
            )
        stepped = make_model(kind, startprob, transmat, means, covars, n_iter=1)
        stepped.fit(X, lengths)
        fixture = {
            "generator": f"hmmlearn {hmmlearn.__version__}, numpy {np.__version__}",
            "covariance_type": kind,
            "startprob": startprob.tolist(),
            "transmat": transmat.tolist(),
            "means": means.tolist(),
            "covars_full": full_covars(model, kind),
            "sequences": [x.tolist() for x in seqs],
            "total_score": float(model.score(X, lengths)),
            "per_sequence": per_seq,
            "em_step": {
                "startprob": stepped.startprob_.tolist(),
                "transmat": stepped.transmat_.tolist(),
                "means": stepped.means_.tolist(),
                "covars_full": full_covars(stepped, kind),
            },
        }
        path = os.path.join(out, f"gaussian_{kind}.json")
        with open(path, "w") as f:
            json.dump(fixture, f, separators=(",", ":"))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
