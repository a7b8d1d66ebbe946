from enum import StrEnum


class Stage(StrEnum):
    AUGMENT = "augment"
    DATASET_STATS = "dataset_stats"
    EVAL_OBJECTS = "eval_objects"
    EVAL_OEP = "eval_oep"
    EXPORT = "export"
    IMPORT = "import"
    PREPARE_OBJECT = "prepare_object"
    REPLAY = "replay"
    REPLAY_FAILURE = "replay_failure"
    REPORT = "report"
    RETARGET = "retarget"
    ROLLOUT = "rollout"
    TELEOP = "teleop"
    TRAIN_BASE = "train_base"
    TRAIN_RESIDUAL = "train_residual"
    WARMUP = "warmup"

    def __str__(self) -> str:
        return str(self.value)
