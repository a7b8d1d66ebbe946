from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.failure import Failure
    from ..models.failure_count import FailureCount


T = TypeVar("T", bound="FailurePage")


@_attrs_define
class FailurePage:
    """A job's failures: one page of them and the counts of all.

    Attributes:
        by_object (list[FailureCount]): Every failure of the job counted per object and condition.
        by_scenario (list[FailureCount]): Every failure of the job counted per scenario (object, environment, pose) and
            condition, largest first.
        items (list[Failure]):
        job_id (int):
        total (int): Failures matching the query (every page).
    """

    by_object: list[FailureCount]
    by_scenario: list[FailureCount]
    items: list[Failure]
    job_id: int
    total: int
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        by_object = []
        for by_object_item_data in self.by_object:
            by_object_item = by_object_item_data.to_dict()
            by_object.append(by_object_item)

        by_scenario = []
        for by_scenario_item_data in self.by_scenario:
            by_scenario_item = by_scenario_item_data.to_dict()
            by_scenario.append(by_scenario_item)

        items = []
        for items_item_data in self.items:
            items_item = items_item_data.to_dict()
            items.append(items_item)

        job_id = self.job_id

        total = self.total

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "by_object": by_object,
                "by_scenario": by_scenario,
                "items": items,
                "job_id": job_id,
                "total": total,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.failure import Failure
        from ..models.failure_count import FailureCount

        d = dict(src_dict)
        by_object = []
        _by_object = d.pop("by_object")
        for by_object_item_data in _by_object:
            by_object_item = FailureCount.from_dict(by_object_item_data)

            by_object.append(by_object_item)

        by_scenario = []
        _by_scenario = d.pop("by_scenario")
        for by_scenario_item_data in _by_scenario:
            by_scenario_item = FailureCount.from_dict(by_scenario_item_data)

            by_scenario.append(by_scenario_item)

        items = []
        _items = d.pop("items")
        for items_item_data in _items:
            items_item = Failure.from_dict(items_item_data)

            items.append(items_item)

        job_id = d.pop("job_id")

        total = d.pop("total")

        failure_page = cls(
            by_object=by_object,
            by_scenario=by_scenario,
            items=items,
            job_id=job_id,
            total=total,
        )

        failure_page.additional_properties = d
        return failure_page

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
