from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="FailureCount")


@_attrs_define
class FailureCount:
    """Failures counted by one key (an object, a scenario) and kind.

    Attributes:
        count (int):
        kind (str):
        object_id (str):
        env_id (int | None | Unset):
        pose_id (int | None | Unset):
    """

    count: int
    kind: str
    object_id: str
    env_id: int | None | Unset = UNSET
    pose_id: int | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        count = self.count

        kind = self.kind

        object_id = self.object_id

        env_id: int | None | Unset
        if isinstance(self.env_id, Unset):
            env_id = UNSET
        else:
            env_id = self.env_id

        pose_id: int | None | Unset
        if isinstance(self.pose_id, Unset):
            pose_id = UNSET
        else:
            pose_id = self.pose_id

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "count": count,
                "kind": kind,
                "object_id": object_id,
            }
        )
        if env_id is not UNSET:
            field_dict["env_id"] = env_id
        if pose_id is not UNSET:
            field_dict["pose_id"] = pose_id

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        count = d.pop("count")

        kind = d.pop("kind")

        object_id = d.pop("object_id")

        def _parse_env_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        env_id = _parse_env_id(d.pop("env_id", UNSET))

        def _parse_pose_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        pose_id = _parse_pose_id(d.pop("pose_id", UNSET))

        failure_count = cls(
            count=count,
            kind=kind,
            object_id=object_id,
            env_id=env_id,
            pose_id=pose_id,
        )

        failure_count.additional_properties = d
        return failure_count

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
