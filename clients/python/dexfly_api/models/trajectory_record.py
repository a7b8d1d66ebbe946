from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="TrajectoryRecord")


@_attrs_define
class TrajectoryRecord:
    """A stored trajectory: its id, dataset and creation time around what the producer wrote.

    Attributes:
        config_hash (str):
        env_id (int):
        iteration (int):
        length (int):
        name (str): The generator's content id.
        object_id (str):
        pose_id (int):
        sha256 (str):
        sim_seed (str): u64 as a decimal string (JSON numbers lose precision past 2^53).
        size_bytes (int):
        source (str):
        success (bool):
        task (str):
        created_at (int):
        dataset_id (int):
        id (int):
        parent (None | str | Unset):
    """

    config_hash: str
    env_id: int
    iteration: int
    length: int
    name: str
    object_id: str
    pose_id: int
    sha256: str
    sim_seed: str
    size_bytes: int
    source: str
    success: bool
    task: str
    created_at: int
    dataset_id: int
    id: int
    parent: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        config_hash = self.config_hash

        env_id = self.env_id

        iteration = self.iteration

        length = self.length

        name = self.name

        object_id = self.object_id

        pose_id = self.pose_id

        sha256 = self.sha256

        sim_seed = self.sim_seed

        size_bytes = self.size_bytes

        source = self.source

        success = self.success

        task = self.task

        created_at = self.created_at

        dataset_id = self.dataset_id

        id = self.id

        parent: None | str | Unset
        if isinstance(self.parent, Unset):
            parent = UNSET
        else:
            parent = self.parent

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "config_hash": config_hash,
                "env_id": env_id,
                "iteration": iteration,
                "length": length,
                "name": name,
                "object_id": object_id,
                "pose_id": pose_id,
                "sha256": sha256,
                "sim_seed": sim_seed,
                "size_bytes": size_bytes,
                "source": source,
                "success": success,
                "task": task,
                "created_at": created_at,
                "dataset_id": dataset_id,
                "id": id,
            }
        )
        if parent is not UNSET:
            field_dict["parent"] = parent

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        config_hash = d.pop("config_hash")

        env_id = d.pop("env_id")

        iteration = d.pop("iteration")

        length = d.pop("length")

        name = d.pop("name")

        object_id = d.pop("object_id")

        pose_id = d.pop("pose_id")

        sha256 = d.pop("sha256")

        sim_seed = d.pop("sim_seed")

        size_bytes = d.pop("size_bytes")

        source = d.pop("source")

        success = d.pop("success")

        task = d.pop("task")

        created_at = d.pop("created_at")

        dataset_id = d.pop("dataset_id")

        id = d.pop("id")

        def _parse_parent(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        parent = _parse_parent(d.pop("parent", UNSET))

        trajectory_record = cls(
            config_hash=config_hash,
            env_id=env_id,
            iteration=iteration,
            length=length,
            name=name,
            object_id=object_id,
            pose_id=pose_id,
            sha256=sha256,
            sim_seed=sim_seed,
            size_bytes=size_bytes,
            source=source,
            success=success,
            task=task,
            created_at=created_at,
            dataset_id=dataset_id,
            id=id,
            parent=parent,
        )

        trajectory_record.additional_properties = d
        return trajectory_record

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
