from enum import StrEnum


class DatasetArchiveFormat(StrEnum):
    HDF5 = "hdf5"
    LEROBOT = "lerobot"
    MCAP = "mcap"

    def __str__(self) -> str:
        return str(self.value)
