"""The data layer: data set specs, CSV frame lists, image/label decoding, HDF5 frame stores, inspection.

Import the submodules directly (`g2a.data.prepare`, `g2a.data.store`, ...): this package imports only the
light `spec` module, so that loading a config does not pull in h5py or Pillow.
"""

from g2a.data.spec import DatasetSpec, FrameList, HeightSpec

__all__ = ["DatasetSpec", "FrameList", "HeightSpec"]
