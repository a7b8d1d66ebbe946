from enum import StrEnum


class UploadObjectFormat(StrEnum):
    HDF5 = "hdf5"
    LEROBOT = "lerobot"
    MCAP = "mcap"

    def __str__(self) -> str:
        return str(self.value)
