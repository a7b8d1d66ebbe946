from enum import StrEnum


class JobRequestPresetType2Type1(StrEnum):
    PAPER = "paper"
    QUICK = "quick"
    SMOKE = "smoke"

    def __str__(self) -> str:
        return str(self.value)
