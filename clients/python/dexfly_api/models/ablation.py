from enum import StrEnum


class Ablation(StrEnum):
    NO_AEP = "no_aep"
    NO_BOTH = "no_both"
    NO_RESIDUAL = "no_residual"

    def __str__(self) -> str:
        return str(self.value)
