from enum import StrEnum


class JobKind(StrEnum):
    AUGMENT = "augment"
    BASELINE = "baseline"
    EVALUATE = "evaluate"
    EXPORT = "export"
    FLYWHEEL = "flywheel"
    IMPORT = "import"
    PREPARE_OBJECT = "prepare_object"
    REPLAY_FAILURE = "replay_failure"
    REPLAY_SEED = "replay_seed"
    RETARGET_SEED = "retarget_seed"
    TELEOP = "teleop"

    def __str__(self) -> str:
        return str(self.value)
