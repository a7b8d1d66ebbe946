from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.catalog_object import CatalogObject
    from ..models.job import Job


T = TypeVar("T", bound="ObjectAccepted")


@_attrs_define
class ObjectAccepted:
    """An accepted upload: the object (status `pending`) and its preparation job.

    Attributes:
        job (Job): A job as the API shows it.
        object_ (CatalogObject): One entry of the object catalog: built in, or uploaded (then with its upload and its
            preparation).
    """

    job: Job
    object_: CatalogObject
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        job = self.job.to_dict()

        object_ = self.object_.to_dict()

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "job": job,
                "object": object_,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.catalog_object import CatalogObject
        from ..models.job import Job

        d = dict(src_dict)
        job = Job.from_dict(d.pop("job"))

        object_ = CatalogObject.from_dict(d.pop("object"))

        object_accepted = cls(
            job=job,
            object_=object_,
        )

        object_accepted.additional_properties = d
        return object_accepted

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
