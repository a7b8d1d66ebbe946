from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.user_object import UserObject


T = TypeVar("T", bound="CatalogObject")


@_attrs_define
class CatalogObject:
    """One entry of the object catalog: built in, or uploaded (then with its upload and its
    preparation).

        Attributes:
            category (str):
            key (str): The id scenarios and jobs name it by (`tennis_ball`, `u3_mug`).
            name (str):
            size_m (float): The largest extent (m).
            source (str): `builtin` or `uploaded`.
            status (str): `ready` for built-in objects; an upload's preparation status otherwise.
            tasks (list[str]):
            version (int):
            mass_kg (float | None | Unset): Stated, or (uploads) once prepared the decomposition's.
            upload (None | Unset | UserObject):
    """

    category: str
    key: str
    name: str
    size_m: float
    source: str
    status: str
    tasks: list[str]
    version: int
    mass_kg: float | None | Unset = UNSET
    upload: None | Unset | UserObject = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.user_object import UserObject

        category = self.category

        key = self.key

        name = self.name

        size_m = self.size_m

        source = self.source

        status = self.status

        tasks = self.tasks

        version = self.version

        mass_kg: float | None | Unset
        if isinstance(self.mass_kg, Unset):
            mass_kg = UNSET
        else:
            mass_kg = self.mass_kg

        upload: dict[str, Any] | None | Unset
        if isinstance(self.upload, Unset):
            upload = UNSET
        elif isinstance(self.upload, UserObject):
            upload = self.upload.to_dict()
        else:
            upload = self.upload

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "category": category,
                "key": key,
                "name": name,
                "size_m": size_m,
                "source": source,
                "status": status,
                "tasks": tasks,
                "version": version,
            }
        )
        if mass_kg is not UNSET:
            field_dict["mass_kg"] = mass_kg
        if upload is not UNSET:
            field_dict["upload"] = upload

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.user_object import UserObject

        d = dict(src_dict)
        category = d.pop("category")

        key = d.pop("key")

        name = d.pop("name")

        size_m = d.pop("size_m")

        source = d.pop("source")

        status = d.pop("status")

        tasks = cast(list[str], d.pop("tasks"))

        version = d.pop("version")

        def _parse_mass_kg(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        mass_kg = _parse_mass_kg(d.pop("mass_kg", UNSET))

        def _parse_upload(data: object) -> None | Unset | UserObject:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                upload_type_0 = UserObject.from_dict(data)

                return upload_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Unset | UserObject, data)

        upload = _parse_upload(d.pop("upload", UNSET))

        catalog_object = cls(
            category=category,
            key=key,
            name=name,
            size_m=size_m,
            source=source,
            status=status,
            tasks=tasks,
            version=version,
            mass_kg=mass_kg,
            upload=upload,
        )

        catalog_object.additional_properties = d
        return catalog_object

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
