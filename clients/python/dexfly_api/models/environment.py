from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.environment_look import EnvironmentLook


T = TypeVar("T", bound="Environment")


@_attrs_define
class Environment:
    """One environment of the catalog (E): table height and friction for physics, the look
    (lighting, ambient light, table and background colour and texture) for the cameras.

        Attributes:
            id (int):
            look (EnvironmentLook): `{table_color, table_texture, background_color, background_texture, lighting, ambient}`
                as in `assets/environments.json`.
            name (str):
            table_friction (float):
            table_height_m (float): World z of the table's top surface (m).
    """

    id: int
    look: EnvironmentLook
    name: str
    table_friction: float
    table_height_m: float
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        id = self.id

        look = self.look.to_dict()

        name = self.name

        table_friction = self.table_friction

        table_height_m = self.table_height_m

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "id": id,
                "look": look,
                "name": name,
                "table_friction": table_friction,
                "table_height_m": table_height_m,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.environment_look import EnvironmentLook

        d = dict(src_dict)
        id = d.pop("id")

        look = EnvironmentLook.from_dict(d.pop("look"))

        name = d.pop("name")

        table_friction = d.pop("table_friction")

        table_height_m = d.pop("table_height_m")

        environment = cls(
            id=id,
            look=look,
            name=name,
            table_friction=table_friction,
            table_height_m=table_height_m,
        )

        environment.additional_properties = d
        return environment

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
