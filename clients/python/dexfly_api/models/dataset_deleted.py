from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

T = TypeVar("T", bound="DatasetDeleted")


@_attrs_define
class DatasetDeleted:
    """What `DELETE /datasets/{id}` removed.

    Attributes:
        bytes_freed (int):
        exports_removed (list[str]): Export folders removed (`exports/dataset-<id>-…`).
        files_kept (int): Its files that derived (or parent) datasets still reference: kept.
        files_removed (int): Trajectory files removed (no other dataset referenced them) and their bytes.
        id (int):
        trajectories (int): Trajectory rows deleted.
    """

    bytes_freed: int
    exports_removed: list[str]
    files_kept: int
    files_removed: int
    id: int
    trajectories: int
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        bytes_freed = self.bytes_freed

        exports_removed = self.exports_removed

        files_kept = self.files_kept

        files_removed = self.files_removed

        id = self.id

        trajectories = self.trajectories

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "bytes_freed": bytes_freed,
                "exports_removed": exports_removed,
                "files_kept": files_kept,
                "files_removed": files_removed,
                "id": id,
                "trajectories": trajectories,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        bytes_freed = d.pop("bytes_freed")

        exports_removed = cast(list[str], d.pop("exports_removed"))

        files_kept = d.pop("files_kept")

        files_removed = d.pop("files_removed")

        id = d.pop("id")

        trajectories = d.pop("trajectories")

        dataset_deleted = cls(
            bytes_freed=bytes_freed,
            exports_removed=exports_removed,
            files_kept=files_kept,
            files_removed=files_removed,
            id=id,
            trajectories=trajectories,
        )

        dataset_deleted.additional_properties = d
        return dataset_deleted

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
