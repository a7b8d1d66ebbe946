from enum import StrEnum


class ExportFormat(StrEnum):
    HDF5 = "hdf5"
    LEROBOT = "lerobot"

    def __str__(self) -> str:
        return str(self.value)
