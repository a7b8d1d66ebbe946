from enum import StrEnum


class BaselineKind(StrEnum):
    HUMAN_DEMO_DEFAULT = "human_demo_default"
    HUMAN_DEMO_ENHANCED = "human_demo_enhanced"
    NO_AEP = "no_aep"
    NO_BOTH = "no_both"
    NO_RESIDUAL = "no_residual"
    REPLAY_ONLY_DEFAULT = "replay_only_default"
    REPLAY_ONLY_ENHANCED = "replay_only_enhanced"

    def __str__(self) -> str:
        return str(self.value)
