from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="Seed")


@_attrs_define
class Seed:
    """A stored seed: what the upload recorded, then its replay's outcome.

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
        created_at (int):
        id (int):
        replay_status (str): pending, succeeded (replayed; see `replay_success`), failed or canceled.
        replay_job_id (int | None | Unset):
        replay_steps (int | None | Unset):
        replay_success (bool | None | Unset): Whether re-simulating the seed's actions succeeded (null until replayed).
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
    created_at: int
    id: int
    replay_status: str
    replay_job_id: int | None | Unset = UNSET
    replay_steps: int | None | Unset = UNSET
    replay_success: bool | None | Unset = UNSET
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

        created_at = self.created_at

        id = self.id

        replay_status = self.replay_status

        replay_job_id: int | None | Unset
        if isinstance(self.replay_job_id, Unset):
            replay_job_id = UNSET
        else:
            replay_job_id = self.replay_job_id

        replay_steps: int | None | Unset
        if isinstance(self.replay_steps, Unset):
            replay_steps = UNSET
        else:
            replay_steps = self.replay_steps

        replay_success: bool | None | Unset
        if isinstance(self.replay_success, Unset):
            replay_success = UNSET
        else:
            replay_success = self.replay_success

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
                "created_at": created_at,
                "id": id,
                "replay_status": replay_status,
            }
        )
        if replay_job_id is not UNSET:
            field_dict["replay_job_id"] = replay_job_id
        if replay_steps is not UNSET:
            field_dict["replay_steps"] = replay_steps
        if replay_success is not UNSET:
            field_dict["replay_success"] = replay_success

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

        created_at = d.pop("created_at")

        id = d.pop("id")

        replay_status = d.pop("replay_status")

        def _parse_replay_job_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        replay_job_id = _parse_replay_job_id(d.pop("replay_job_id", UNSET))

        def _parse_replay_steps(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        replay_steps = _parse_replay_steps(d.pop("replay_steps", UNSET))

        def _parse_replay_success(data: object) -> bool | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(bool | None | Unset, data)

        replay_success = _parse_replay_success(d.pop("replay_success", UNSET))

        seed = cls(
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
            created_at=created_at,
            id=id,
            replay_status=replay_status,
            replay_job_id=replay_job_id,
            replay_steps=replay_steps,
            replay_success=replay_success,
        )

        seed.additional_properties = d
        return seed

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
