from enum import StrEnum


class SourceSelect(StrEnum):
    NEAREST = "nearest"
    RANDOM = "random"

    def __str__(self) -> str:
        return str(self.value)
