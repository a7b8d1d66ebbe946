from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="NewObject")


@_attrs_define
class NewObject:
    """A validated upload, already moved to its final path.

    Attributes:
        category (str):
        closed (bool): Every edge shared by exactly two triangles.
        extents_m (list[float]): Bounding-box size in metres.
        format_ (str): obj, stl, ply or glb.
        friction (float):
        name (str):
        restitution (float):
        sha256 (str):
        size_bytes (int):
        tasks (list[str]):
        triangles (int):
        units (str): The file's length unit (m, cm, mm, in).
        vertices (int):
        density_kg_m3 (float | None | Unset):
        mass_kg (float | None | Unset):
        mesh_volume_m3 (float | None | Unset): The closed surface's enclosed volume.
    """

    category: str
    closed: bool
    extents_m: list[float]
    format_: str
    friction: float
    name: str
    restitution: float
    sha256: str
    size_bytes: int
    tasks: list[str]
    triangles: int
    units: str
    vertices: int
    density_kg_m3: float | None | Unset = UNSET
    mass_kg: float | None | Unset = UNSET
    mesh_volume_m3: float | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        category = self.category

        closed = self.closed

        extents_m = self.extents_m

        format_ = self.format_

        friction = self.friction

        name = self.name

        restitution = self.restitution

        sha256 = self.sha256

        size_bytes = self.size_bytes

        tasks = self.tasks

        triangles = self.triangles

        units = self.units

        vertices = self.vertices

        density_kg_m3: float | None | Unset
        if isinstance(self.density_kg_m3, Unset):
            density_kg_m3 = UNSET
        else:
            density_kg_m3 = self.density_kg_m3

        mass_kg: float | None | Unset
        if isinstance(self.mass_kg, Unset):
            mass_kg = UNSET
        else:
            mass_kg = self.mass_kg

        mesh_volume_m3: float | None | Unset
        if isinstance(self.mesh_volume_m3, Unset):
            mesh_volume_m3 = UNSET
        else:
            mesh_volume_m3 = self.mesh_volume_m3

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "category": category,
                "closed": closed,
                "extents_m": extents_m,
                "format": format_,
                "friction": friction,
                "name": name,
                "restitution": restitution,
                "sha256": sha256,
                "size_bytes": size_bytes,
                "tasks": tasks,
                "triangles": triangles,
                "units": units,
                "vertices": vertices,
            }
        )
        if density_kg_m3 is not UNSET:
            field_dict["density_kg_m3"] = density_kg_m3
        if mass_kg is not UNSET:
            field_dict["mass_kg"] = mass_kg
        if mesh_volume_m3 is not UNSET:
            field_dict["mesh_volume_m3"] = mesh_volume_m3

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        category = d.pop("category")

        closed = d.pop("closed")

        extents_m = cast(list[float], d.pop("extents_m"))

        format_ = d.pop("format")

        friction = d.pop("friction")

        name = d.pop("name")

        restitution = d.pop("restitution")

        sha256 = d.pop("sha256")

        size_bytes = d.pop("size_bytes")

        tasks = cast(list[str], d.pop("tasks"))

        triangles = d.pop("triangles")

        units = d.pop("units")

        vertices = d.pop("vertices")

        def _parse_density_kg_m3(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        density_kg_m3 = _parse_density_kg_m3(d.pop("density_kg_m3", UNSET))

        def _parse_mass_kg(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        mass_kg = _parse_mass_kg(d.pop("mass_kg", UNSET))

        def _parse_mesh_volume_m3(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        mesh_volume_m3 = _parse_mesh_volume_m3(d.pop("mesh_volume_m3", UNSET))

        new_object = cls(
            category=category,
            closed=closed,
            extents_m=extents_m,
            format_=format_,
            friction=friction,
            name=name,
            restitution=restitution,
            sha256=sha256,
            size_bytes=size_bytes,
            tasks=tasks,
            triangles=triangles,
            units=units,
            vertices=vertices,
            density_kg_m3=density_kg_m3,
            mass_kg=mass_kg,
            mesh_volume_m3=mesh_volume_m3,
        )

        new_object.additional_properties = d
        return new_object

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
