from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="NewSeed")


@_attrs_define
class NewSeed:
    """A validated upload, already moved to its final path.

    Attributes:
        env_id (int):
        object_id (str):
        pose_id (int):
        recorded_success (bool): The success flag the file records.
        robot (str):
        sha256 (str):
        size_bytes (int):
        source (str): `seed` (an uploaded file) or `teleop` (made from a hand-tracking recording): the
            trajectory's own source.
        steps (int): Control steps.
        task (str):
    """

    env_id: int
    object_id: str
    pose_id: int
    recorded_success: bool
    robot: str
    sha256: str
    size_bytes: int
    source: str
    steps: int
    task: str
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        env_id = self.env_id

        object_id = self.object_id

        pose_id = self.pose_id

        recorded_success = self.recorded_success

        robot = self.robot

        sha256 = self.sha256

        size_bytes = self.size_bytes

        source = self.source

        steps = self.steps

        task = self.task

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "env_id": env_id,
                "object_id": object_id,
                "pose_id": pose_id,
                "recorded_success": recorded_success,
                "robot": robot,
                "sha256": sha256,
                "size_bytes": size_bytes,
                "source": source,
                "steps": steps,
                "task": task,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        env_id = d.pop("env_id")

        object_id = d.pop("object_id")

        pose_id = d.pop("pose_id")

        recorded_success = d.pop("recorded_success")

        robot = d.pop("robot")

        sha256 = d.pop("sha256")

        size_bytes = d.pop("size_bytes")

        source = d.pop("source")

        steps = d.pop("steps")

        task = d.pop("task")

        new_seed = cls(
            env_id=env_id,
            object_id=object_id,
            pose_id=pose_id,
            recorded_success=recorded_success,
            robot=robot,
            sha256=sha256,
            size_bytes=size_bytes,
            source=source,
            steps=steps,
            task=task,
        )

        new_seed.additional_properties = d
        return new_seed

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
