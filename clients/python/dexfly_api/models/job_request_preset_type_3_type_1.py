from enum import StrEnum


class JobRequestPresetType3Type1(StrEnum):
    PAPER = "paper"
    QUICK = "quick"
    SMOKE = "smoke"

    def __str__(self) -> str:
        return str(self.value)
