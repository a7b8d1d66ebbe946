from enum import StrEnum


class AepObjects(StrEnum):
    COLLECTED = "collected"
    INTRODUCED = "introduced"

    def __str__(self) -> str:
        return str(self.value)
