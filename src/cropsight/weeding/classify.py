"""003_ §3.6 crop / non-crop classification: PCA + one of eight classifiers, 10-fold CV.

Every model is ``StandardScaler → PCA (keeps pca_variance of the variance) → classifier``.
The eight are 003_'s: logistic regression, k-nearest neighbours (k = 5), a small MLP
(hidden layers (5, 2), as 003_'s ANN), LDA, QDA, an RBF SVM (γ = 0.01, C = 100), a random
forest (500 trees) and AdaBoost on depth-4 trees (100 rounds, learning rate 0.2), the
tuned settings of 003_ Tables 3-5 (the SVM's probabilities by Platt scaling,
scikit-learn's ``CalibratedClassifierCV``). :func:`compare_classifiers` prints the training and
CV errors with the false-positive and false-negative rates, like those tables.
"""

from __future__ import annotations

import dataclasses
import logging
import pickle
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
from scipy.special import expit

from cropsight.errors import InputError
from cropsight.weeding.config import ClassifierConfig

__all__ = [
    "CLASSIFIER_NAMES",
    "make_classifier",
    "ComparisonRow",
    "compare_classifiers",
    "format_comparison",
    "CropClassifier",
    "label_plants",
]

log = logging.getLogger("cropsight.weeding")

CLASSIFIER_NAMES = ("lr", "knn", "mlp", "lda", "qda", "svm", "rf", "adaboost")
#: hidden layers of the MLP (003_'s ANN: (5, 2)) and QDA covariance regularisation
MLP_LAYERS = (5, 2)
QDA_REGULARISATION = 0.01


def _params(name: str, cfg: ClassifierConfig) -> str:
    return {
        "lr": "none", "knn": f"K = {cfg.knn_neighbours}", "mlp": f"layers = {MLP_LAYERS}",
        "lda": "none", "qda": f"reg = {QDA_REGULARISATION}",
        "svm": f"radial, gamma = {cfg.svm_gamma:g}, C = {cfg.svm_cost:g}",
        "rf": f"N = {cfg.forest_trees}",
        "adaboost": f"depth {cfg.boosting_depth}, {cfg.boosting_rounds} rounds, "
                    f"nu = {cfg.boosting_rate:g}",
    }[name]
MODEL_FORMAT = "cropsight.weeding.CropClassifier"
MODEL_FORMAT_VERSION = 1


def _versions() -> dict[str, str]:
    out = {"numpy": np.__version__}
    for dist in ("cropsight", "scikit-learn"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "unknown"
    return out


def make_classifier(name: str, config: ClassifierConfig | None = None):
    """The scikit-learn pipeline (scaler, PCA, classifier) called ``name``."""
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.decomposition import PCA
    from sklearn.discriminant_analysis import (
        LinearDiscriminantAnalysis,
        QuadraticDiscriminantAnalysis,
    )
    from sklearn.ensemble import AdaBoostClassifier, RandomForestClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.neural_network import MLPClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC
    from sklearn.tree import DecisionTreeClassifier

    cfg = config if config is not None else ClassifierConfig()
    seed = cfg.seed
    models = {
        "lr": lambda: LogisticRegression(max_iter=2000),
        "knn": lambda: KNeighborsClassifier(n_neighbors=cfg.knn_neighbours),
        "mlp": lambda: MLPClassifier(hidden_layer_sizes=MLP_LAYERS, solver="lbfgs",
                                     max_iter=2000, random_state=seed),
        "lda": lambda: LinearDiscriminantAnalysis(),
        "qda": lambda: QuadraticDiscriminantAnalysis(reg_param=QDA_REGULARISATION),
        "svm": lambda: CalibratedClassifierCV(
            SVC(kernel="rbf", gamma=cfg.svm_gamma, C=cfg.svm_cost, random_state=seed),
            ensemble=False),
        "rf": lambda: RandomForestClassifier(n_estimators=cfg.forest_trees, random_state=seed),
        "adaboost": lambda: AdaBoostClassifier(
            DecisionTreeClassifier(max_depth=cfg.boosting_depth),
            n_estimators=cfg.boosting_rounds, learning_rate=cfg.boosting_rate, random_state=seed),
    }
    if name not in models:
        raise InputError(f"unknown classifier {name!r}; choose one of {CLASSIFIER_NAMES}")
    return make_pipeline(StandardScaler(), PCA(n_components=cfg.pca_variance,
                                               svd_solver="full"), models[name]())


def _check_xy(X, y) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, np.float64)
    y = np.asarray(y)
    if X.ndim != 2 or y.shape != (X.shape[0],):
        raise InputError(f"features must be (N, F) with labels (N,), got {X.shape}, {y.shape}")
    if y.dtype != bool:
        raise InputError(f"labels must be bool (True = crop), got {y.dtype}")
    if not np.all(np.isfinite(X)):
        raise InputError("features contain NaN or inf")
    if y.all() or not y.any():
        raise InputError("the labels hold one class only; need crops and weeds")
    return X, y


@dataclasses.dataclass(frozen=True)
class ComparisonRow:
    """One line of the comparison table (errors as ratios in [0, 1])."""

    model: str
    params: str
    training_error_ratio: float
    cv_error_ratio: float
    false_positive_ratio: float  # weeds called crop / all plants
    false_negative_ratio: float  # crops called weed / all plants
    crop_recall_ratio: float
    weed_recall_ratio: float


def compare_classifiers(X, y, config: ClassifierConfig | None = None,
                        names: tuple[str, ...] = CLASSIFIER_NAMES) -> list[ComparisonRow]:
    """Training and stratified k-fold CV errors of each classifier (003_ Tables 3-5); a
    classifier that cannot be fitted on these data (e.g. LDA with fewer samples of a class
    than features) gets a row of NaN whose parameters say why."""
    from sklearn.model_selection import StratifiedKFold, cross_val_predict

    cfg = config if config is not None else ClassifierConfig()
    X, y = _check_xy(X, y)
    folds = min(cfg.cv_folds, int(min(y.sum(), (~y).sum())))
    if folds < 2:
        raise InputError("need at least two examples of each class for cross-validation")
    cv = StratifiedKFold(n_splits=folds, shuffle=True, random_state=cfg.seed)
    rows = []
    for name in names:
        model = make_classifier(name, cfg)
        try:
            pred = cross_val_predict(model, X, y, cv=cv).astype(bool)
            train_err = float(np.mean(model.fit(X, y).predict(X).astype(bool) != y))
        except (np.linalg.LinAlgError, ValueError) as exc:  # e.g. LDA on too few samples
            nan = float("nan")
            rows.append(ComparisonRow(name, f"failed: {str(exc)[:40]}", nan, nan, nan, nan,
                                      nan, nan))
            continue
        rows.append(ComparisonRow(
            name, _params(name, cfg), train_err, float(np.mean(pred != y)),
            float(np.mean(pred & ~y)), float(np.mean(~pred & y)),
            float(np.mean(pred[y])), float(np.mean(~pred[~y])),
        ))
    return rows


def format_comparison(rows: list[ComparisonRow]) -> str:
    """A plain-text table like 003_ Tables 3-5 (errors in %)."""
    head = (f"{'model':<9} {'parameters':<30} {'train err':>9} {'CV err':>7} {'FP':>6} "
            f"{'FN':>6} {'crop recall':>11} {'weed recall':>11}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.model:<9} {r.params:<30} {100 * r.training_error_ratio:8.1f}% "
            f"{100 * r.cv_error_ratio:6.1f}% {100 * r.false_positive_ratio:5.1f}% "
            f"{100 * r.false_negative_ratio:5.1f}% {100 * r.crop_recall_ratio:10.1f}% "
            f"{100 * r.weed_recall_ratio:10.1f}%")
    return "\n".join(lines)


class CropClassifier:
    """P(crop) of each extracted plant from its 61 features (:data:`PLANT_FEATURES`)."""

    def __init__(self, config: ClassifierConfig | None = None) -> None:
        self.config = config if config is not None else ClassifierConfig()
        self.model = None
        self._fast = None  # cached boosting tables (see _boosting_tables)
        self.versions: dict[str, str] = {}
        self.trained_on = ""
        self.n_features = 0
        self.with_leaves = True
        self.leaf_model = None  # 003_'s first layer: crop leaf or not, from 11 leaf features

    def fit(self, X, y, trained_on: str = "labelled plants", with_leaves: bool = True
            ) -> CropClassifier:
        """Fit on (N, F) features and (N,) bool labels (True = crop); ``with_leaves`` says
        whether the leaf statistics were extracted (the pipeline must then extract them)."""
        X, y = _check_xy(X, y)
        self.with_leaves = bool(with_leaves)
        self.leaf_model = None  # one layer (fit_two_layer adds the first layer back)
        self.model = make_classifier(self.config.model, self.config).fit(X, y)
        self._fast = None
        self.versions, self.trained_on, self.n_features = _versions(), trained_on, X.shape[1]
        rounds = len(getattr(self.model[-1], "estimators_", ())) if (
            self.config.model == "adaboost") else 0
        if 0 < rounds < self.config.boosting_rounds:
            log.warning(
                "AdaBoost stopped after %d of %d rounds: a tree separates the %d training "
                "plants without error, so P(crop) takes at most %d values; for a graded P(crop) "
                "train svm, lr or rf (ClassifierConfig.model) or add harder examples",
                rounds, self.config.boosting_rounds, len(y), 2 ** rounds)
        return self

    def fit_two_layer(self, feature_sets, plant_labels, leaf_labels,
                      trained_on: str = "labelled plants") -> CropClassifier:
        """003_ §3.6 two-layer scheme: fit the first layer (crop leaf or not) on every
        leaf's 11 features, then the crop / non-crop layer on the canopy features plus the
        statistics of the leaves the first layer keeps.

        Args:
            feature_sets: per frame a :class:`~cropsight.weeding.features.PlantFeatures`.
            plant_labels: per frame (K,) bool, True = crop plant.
            leaf_labels: per frame (L,) bool, True = a leaf of a crop plant.
        """
        from cropsight.weeding.features import plant_matrix

        sets, ys, ls = list(feature_sets), list(plant_labels), list(leaf_labels)
        if not sets or not (len(sets) == len(ys) == len(ls)):
            raise InputError("need matching lists of features, plant labels and leaf labels")
        LX = np.concatenate([f.leaves for f in sets])
        LY = np.concatenate([np.asarray(v, bool) for v in ls])
        if LX.shape[0] != LY.shape[0]:
            raise InputError(f"{LX.shape[0]} leaves but {LY.shape[0]} leaf labels")
        if LY.size and (LY.all() or not LY.any()):
            which = "crops" if LY.all() else "weeds"
            raise InputError(
                f"the leaf layer (003_ §3.6 layer 1) needs leaves of crops and of weeds, but "
                f"all {LY.size} extracted leaves lie on {which} (weed leaves smaller than "
                "leaves.min_leaf_area_px are not extracted): label more or larger frames "
                "with weeds, or train one layer (--layers 1)")
        LX, LY = _check_xy(LX, LY)
        self.leaf_model = make_classifier(self.config.model, self.config).fit(LX, LY)
        keep = [self._leaf_keep(f) for f in sets]
        X = np.concatenate([plant_matrix(f.canopy, f.leaves, f.leaf_plant, k)
                            for f, k in zip(sets, keep, strict=True)])
        leaf_model = self.leaf_model
        self.fit(X, np.concatenate(ys), trained_on, with_leaves=True)
        self.leaf_model = leaf_model
        return self

    def _leaf_keep(self, features) -> np.ndarray:
        """(L,) bool: leaves the first layer calls crop leaves (all when there is none)."""
        if self.leaf_model is None or len(features.leaves) == 0:
            return np.ones(len(features.leaves), bool)
        return self.leaf_model.predict(np.asarray(features.leaves, np.float64)).astype(bool)

    def predict_proba(self, features) -> np.ndarray:
        """(K,) P(crop) from a PlantFeatures or a (K, F) matrix (a two-layer model needs the
        PlantFeatures: its leaves pass the first layer before their statistics are taken)."""
        if self.model is None:
            raise InputError("CropClassifier is not fitted: fit() or load() it")
        if self.leaf_model is not None:
            if not hasattr(features, "leaves"):
                raise InputError("a two-layer classifier needs PlantFeatures, not a matrix")
            from cropsight.weeding.features import plant_matrix

            features = plant_matrix(features.canopy, features.leaves, features.leaf_plant,
                                    self._leaf_keep(features))
        X = np.asarray(getattr(features, "matrix", features), np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            raise InputError(f"expected (K, {self.n_features}) features, got {X.shape}")
        if X.shape[0] == 0:
            return np.zeros(0)
        crop_col = int(np.flatnonzero(self.model.classes_ == True)[0])  # noqa: E712
        fast = self._boosting_tables()
        if fast is not None:  # same numbers as scikit-learn, without its per-tree checks
            trees, signs, scale = fast
            Z = np.ascontiguousarray(self.model[:-1].transform(X), dtype=np.float32)
            d = sum(sign[tree.apply(Z)] for tree, sign in zip(trees, signs, strict=True))
            p1 = expit(d * scale)
            return p1 if crop_col == 1 else 1.0 - p1
        return self.model.predict_proba(X)[:, crop_col]

    def _boosting_tables(self):
        """For a binary SAMME AdaBoost on decision trees (the default): per tree its
        ``tree_`` and a per-node vote ±w (w = estimator weight; + for ``classes_[1]``), and
        the factor making Σ votes scikit-learn's decision d, P(classes_[1]) = expit(d);
        None for any other model (scikit-learn evaluates it)."""
        if getattr(self, "_fast", None) is not None or self.model is None:
            return getattr(self, "_fast", None)
        from sklearn.ensemble import AdaBoostClassifier
        from sklearn.pipeline import Pipeline

        boost = self.model[-1] if isinstance(self.model, Pipeline) else None
        if (not isinstance(boost, AdaBoostClassifier) or boost.n_classes_ != 2
                or getattr(boost, "algorithm", "SAMME") not in ("SAMME", "deprecated")):
            return None
        trees, signs = [], []
        used = boost.estimator_weights_[:len(boost.estimators_)]  # boosting may stop early
        for est, w in zip(boost.estimators_, used, strict=True):
            leaf_class = est.classes_[np.argmax(est.tree_.value[:, 0, :], axis=1)]
            signs.append(np.where(leaf_class == boost.classes_[1], w, -w))
            trees.append(est.tree_)
        # d = Σ 2 w ±1 / Σ w (scikit-learn's binary decision_function); P = softmax(±d/2)
        self._fast = (trees, signs, 2.0 / float(np.sum(boost.estimator_weights_)))
        return self._fast

    def save(self, path: str | Path) -> Path:
        """Pickle the fitted model with its config and library versions."""
        if self.model is None:
            raise InputError("cannot save an unfitted CropClassifier")
        path = Path(path)
        path.write_bytes(pickle.dumps({
            "format": MODEL_FORMAT, "format_version": MODEL_FORMAT_VERSION,
            "config": self.config.model_dump(mode="json"), "model": self.model,
            "versions": self.versions, "trained_on": self.trained_on,
            "n_features": self.n_features, "with_leaves": self.with_leaves,
            "leaf_model": self.leaf_model,
        }))
        return path

    @classmethod
    def load(cls, path: str | Path) -> CropClassifier:
        """Read a model from :meth:`save`; raises InputError when it was made with other
        library versions (a pickled scikit-learn model is only safe with its own version):
        retrain with ``cropsight train weeding``. Only load files you trust (pickle)."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"crop classifier file not found: {path}")
        try:
            data = pickle.loads(path.read_bytes())
        except Exception as exc:  # noqa: BLE001 - any unpickling failure is a bad file
            raise InputError(f"{path} is not a saved CropClassifier ({exc})") from None
        if not isinstance(data, dict) or data.get("format") != MODEL_FORMAT:
            raise InputError(f"{path} is not a saved CropClassifier")
        now = _versions()
        if data.get("versions", {}).get("scikit-learn") != now["scikit-learn"]:
            raise InputError(
                f"{path} was made with scikit-learn {data.get('versions', {}).get('scikit-learn')}"
                f", this is {now['scikit-learn']}: retrain with `cropsight train weeding`")
        out = cls(ClassifierConfig.from_dict(data["config"]))
        out.model, out.versions = data["model"], data["versions"]
        out.trained_on, out.n_features = data["trained_on"], int(data["n_features"])
        out.with_leaves = bool(data.get("with_leaves", True))
        out.leaf_model = data.get("leaf_model")
        return out


def label_plants(plant_labels: np.ndarray, truth_instances: np.ndarray, n_crop: int
                 ) -> np.ndarray:
    """(K,) bool: plant k is a crop when most of its pixels lie on crop instances 1..n_crop."""
    if plant_labels.shape != truth_instances.shape:
        raise InputError("plant labels and truth instances must have the same shape")
    k = int(plant_labels.max())
    on = plant_labels > 0
    crop = (truth_instances[on] >= 1) & (truth_instances[on] <= n_crop)
    total = np.bincount(plant_labels[on], minlength=k + 1)[1:]
    crops = np.bincount(plant_labels[on], weights=crop, minlength=k + 1)[1:]
    return crops > 0.5 * np.maximum(total, 1)
