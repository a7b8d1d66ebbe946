from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.parent_ref import ParentRef


T = TypeVar("T", bound="Lineage")


@_attrs_define
class Lineage:
    """Where a dataset comes from and what was made of it.

    Attributes:
        children (list[int]): The datasets derived from it, oldest first.
        parents (list[ParentRef]): The datasets it was derived from, in the operation's order (empty for a job's
            dataset).
    """

    children: list[int]
    parents: list[ParentRef]
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        children = self.children

        parents = []
        for parents_item_data in self.parents:
            parents_item = parents_item_data.to_dict()
            parents.append(parents_item)

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "children": children,
                "parents": parents,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.parent_ref import ParentRef

        d = dict(src_dict)
        children = cast(list[int], d.pop("children"))

        parents = []
        _parents = d.pop("parents")
        for parents_item_data in _parents:
            parents_item = ParentRef.from_dict(parents_item_data)

            parents.append(parents_item)

        lineage = cls(
            children=children,
            parents=parents,
        )

        lineage.additional_properties = d
        return lineage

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
