"""Where a grasp store lives: a local path, or any URL that fsspec and Zarr open (``file:///shared/grasps.zarr``,
``s3://bucket/grasps.zarr``, ``gs://...``, ``memory://...``), so that the machines of a cluster can read one store.

Credentials for object stores come the way fsspec finds them (environment variables such as AWS_ACCESS_KEY_ID, or
the provider's config files); the provider's fsspec package must be installed (``s3fs``, ``gcsfs``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import zarr


class StoreLocation:
    """A store's place: ``path`` for a local folder, else ``fs`` / ``fs_path`` of its fsspec filesystem."""

    def __init__(self, where: str | Path):
        self.text = str(where)
        self.is_url = "://" in self.text
        self.path = None if self.is_url else Path(self.text)
        self.options: dict = {}
        if self.is_url:
            import fsspec

            try:
                self.fs, self.fs_path = fsspec.core.url_to_fs(self.text)
            except (ImportError, ValueError) as e:
                raise ValueError(f"{self.text}: cannot open this store URL ({e})") from e
            protocols = (self.fs.protocol,) if isinstance(self.fs.protocol, str) else tuple(self.fs.protocol)
            if {"file", "local"} & set(protocols):
                self.options = {"auto_mkdir": True}  # a local filesystem makes the chunk folders itself

    def __str__(self) -> str:
        return self.text

    def exists(self) -> bool:
        return self.path.exists() if self.path is not None else bool(self.fs.exists(self.fs_path))

    def remove(self) -> None:
        if self.path is not None:
            shutil.rmtree(self.path)
        else:
            self.fs.rm(self.fs_path, recursive=True)

    def open_group(self, mode: str) -> zarr.Group:
        if self.path is not None:
            return zarr.open_group(str(self.path), mode=mode)
        return zarr.open_group(self.text, mode=mode, storage_options=self.options or None)
