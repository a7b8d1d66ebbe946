from enum import StrEnum


class DeriveOp(StrEnum):
    FILTER = "filter"
    MERGE = "merge"
    SAMPLE = "sample"
    SPLIT = "split"

    def __str__(self) -> str:
        return str(self.value)
