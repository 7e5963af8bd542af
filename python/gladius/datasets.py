"""Where a dataset lies: a path, a Minari dataset id, or a minari.MinariDataset."""

import os


def minari_datasets_root():
    """The folder Minari keeps datasets in, as minari.load_dataset finds it.

    MINARI_DATASETS_PATH when set (even to ""), else ~/.minari/datasets.
    """
    root = os.environ.get("MINARI_DATASETS_PATH")
    if root is not None:
        return root
    return os.path.join(os.path.expanduser("~"), ".minari", "datasets")


def dataset_path(dataset):
    """The path gladius reads for `dataset`.

    - a minari.MinariDataset: its data folder (``dataset.spec.data_path``);
    - an os.PathLike: that path;
    - a str naming an existing file or folder: that path;
    - any other str: a Minari dataset id such as "cartpole/medium-v0", resolved under
      minari_datasets_root().
    """
    spec = getattr(dataset, "spec", None)
    data_path = getattr(spec, "data_path", None)
    if data_path is not None:
        return os.fspath(data_path)
    if isinstance(dataset, os.PathLike):
        return os.fspath(dataset)
    if not isinstance(dataset, str):
        raise TypeError(
            "dataset must be a path, a Minari dataset id or a minari.MinariDataset, not "
            f"{type(dataset).__name__}"
        )
    if os.path.exists(dataset):
        return dataset
    root = minari_datasets_root()
    candidate = os.path.join(root, dataset)
    if os.path.exists(candidate):
        return candidate
    raise FileNotFoundError(
        f"dataset {dataset!r} is neither an existing path nor a Minari dataset id under {root} "
        "(MINARI_DATASETS_PATH, default ~/.minari/datasets); give the dataset's folder, its "
        "full id with version (e.g. 'cartpole/medium-v0'), or a minari.MinariDataset"
    )
