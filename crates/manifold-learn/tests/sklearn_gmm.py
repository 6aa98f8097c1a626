"""scikit-learn's GaussianMixture on the data and start the Rust test writes (JSON on stdin).

Prints one JSON object: the mean log-likelihood per sample (`score`), the BIC, weights, means and
covariances after `max_iter` EM iterations with `tol = 0` from the given start.
"""
import json
import sys
import warnings

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture

job = json.load(sys.stdin)
x = np.asarray(job["data"], dtype=float).reshape(-1, job["dim"])
k, d = len(job["weights"]), job["dim"]
means = np.asarray(job["means"], dtype=float).reshape(k, d)
covs = np.asarray(job["covariances"], dtype=float).reshape(k, d, d)
precisions = np.linalg.inv(covs)
gm = GaussianMixture(
    n_components=k,
    covariance_type="full",
    tol=0.0,
    reg_covar=job["reg_covar"],
    max_iter=job["max_iter"],
    weights_init=np.asarray(job["weights"], dtype=float),
    means_init=means,
    precisions_init=precisions,
)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", ConvergenceWarning)
    gm.fit(x)
print(
    json.dumps(
        {
            "score": gm.score(x),
            "bic": gm.bic(x),
            "iterations": int(gm.n_iter_),
            "weights": gm.weights_.tolist(),
            "means": gm.means_.ravel().tolist(),
            "covariances": gm.covariances_.ravel().tolist(),
        }
    )
)
