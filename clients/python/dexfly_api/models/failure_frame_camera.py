from enum import StrEnum


class FailureFrameCamera(StrEnum):
    FRONT = "front"
    TOP = "top"
    WRIST = "wrist"
    WRIST_LEFT = "wrist_left"

    def __str__(self) -> str:
        return str(self.value)
