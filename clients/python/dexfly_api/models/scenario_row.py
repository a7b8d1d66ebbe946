from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="ScenarioRow")


@_attrs_define
class ScenarioRow:
    """
    Attributes:
        attempts (int):
        env_id (int):
        object_id (str):
        pose_id (int):
        scenario_index (int):
        successes (int):
    """

    attempts: int
    env_id: int
    object_id: str
    pose_id: int
    scenario_index: int
    successes: int
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        attempts = self.attempts

        env_id = self.env_id

        object_id = self.object_id

        pose_id = self.pose_id

        scenario_index = self.scenario_index

        successes = self.successes

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "attempts": attempts,
                "env_id": env_id,
                "object_id": object_id,
                "pose_id": pose_id,
                "scenario_index": scenario_index,
                "successes": successes,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        attempts = d.pop("attempts")

        env_id = d.pop("env_id")

        object_id = d.pop("object_id")

        pose_id = d.pop("pose_id")

        scenario_index = d.pop("scenario_index")

        successes = d.pop("successes")

        scenario_row = cls(
            attempts=attempts,
            env_id=env_id,
            object_id=object_id,
            pose_id=pose_id,
            scenario_index=scenario_index,
            successes=successes,
        )

        scenario_row.additional_properties = d
        return scenario_row

    @property
    def additional_keys(self) -> list[str]:
        return list(self.additional_properties.keys())

    def __getitem__(self, key: str) -> Any:
        return self.additional_properties[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.additional_properties[key] = value

    def __delitem__(self, key: str) -> None:
        del self.additional_properties[key]

    def __contains__(self, key: str) -> bool:
        return key in self.additional_properties
