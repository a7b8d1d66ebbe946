from enum import StrEnum


class CreateImportTask(StrEnum):
    GRASP = "grasp"
    HANDOVER = "handover"
    LIFT = "lift"
    POUR = "pour"

    def __str__(self) -> str:
        return str(self.value)
