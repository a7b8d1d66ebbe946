from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

T = TypeVar("T", bound="UserObject")


@_attrs_define
class UserObject:
    """A stored object: the upload, then its preparation's outcome.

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
        created_at (int):
        id (int):
        object_key (str): The catalog id jobs and scenarios name it by (`u<id>_<name>`).
        status (str): pending, ready, rejected (a check failed: see `reason`), failed or canceled.
        version (int):
        density_kg_m3 (float | None | Unset):
        mass_kg (float | None | Unset):
        mesh_volume_m3 (float | None | Unset): The closed surface's enclosed volume.
        hull_count (int | None | Unset):
        prepare_job_id (int | None | Unset):
        prepared_at (int | None | Unset):
        prepared_mass_kg (float | None | Unset):
        reason (None | str | Unset):
        volume_m3 (float | None | Unset): The convex decomposition's volume.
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
    created_at: int
    id: int
    object_key: str
    status: str
    version: int
    density_kg_m3: float | None | Unset = UNSET
    mass_kg: float | None | Unset = UNSET
    mesh_volume_m3: float | None | Unset = UNSET
    hull_count: int | None | Unset = UNSET
    prepare_job_id: int | None | Unset = UNSET
    prepared_at: int | None | Unset = UNSET
    prepared_mass_kg: float | None | Unset = UNSET
    reason: None | str | Unset = UNSET
    volume_m3: float | None | Unset = UNSET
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

        created_at = self.created_at

        id = self.id

        object_key = self.object_key

        status = self.status

        version = self.version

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

        hull_count: int | None | Unset
        if isinstance(self.hull_count, Unset):
            hull_count = UNSET
        else:
            hull_count = self.hull_count

        prepare_job_id: int | None | Unset
        if isinstance(self.prepare_job_id, Unset):
            prepare_job_id = UNSET
        else:
            prepare_job_id = self.prepare_job_id

        prepared_at: int | None | Unset
        if isinstance(self.prepared_at, Unset):
            prepared_at = UNSET
        else:
            prepared_at = self.prepared_at

        prepared_mass_kg: float | None | Unset
        if isinstance(self.prepared_mass_kg, Unset):
            prepared_mass_kg = UNSET
        else:
            prepared_mass_kg = self.prepared_mass_kg

        reason: None | str | Unset
        if isinstance(self.reason, Unset):
            reason = UNSET
        else:
            reason = self.reason

        volume_m3: float | None | Unset
        if isinstance(self.volume_m3, Unset):
            volume_m3 = UNSET
        else:
            volume_m3 = self.volume_m3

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
                "created_at": created_at,
                "id": id,
                "object_key": object_key,
                "status": status,
                "version": version,
            }
        )
        if density_kg_m3 is not UNSET:
            field_dict["density_kg_m3"] = density_kg_m3
        if mass_kg is not UNSET:
            field_dict["mass_kg"] = mass_kg
        if mesh_volume_m3 is not UNSET:
            field_dict["mesh_volume_m3"] = mesh_volume_m3
        if hull_count is not UNSET:
            field_dict["hull_count"] = hull_count
        if prepare_job_id is not UNSET:
            field_dict["prepare_job_id"] = prepare_job_id
        if prepared_at is not UNSET:
            field_dict["prepared_at"] = prepared_at
        if prepared_mass_kg is not UNSET:
            field_dict["prepared_mass_kg"] = prepared_mass_kg
        if reason is not UNSET:
            field_dict["reason"] = reason
        if volume_m3 is not UNSET:
            field_dict["volume_m3"] = volume_m3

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

        created_at = d.pop("created_at")

        id = d.pop("id")

        object_key = d.pop("object_key")

        status = d.pop("status")

        version = d.pop("version")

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

        def _parse_hull_count(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        hull_count = _parse_hull_count(d.pop("hull_count", UNSET))

        def _parse_prepare_job_id(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        prepare_job_id = _parse_prepare_job_id(d.pop("prepare_job_id", UNSET))

        def _parse_prepared_at(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        prepared_at = _parse_prepared_at(d.pop("prepared_at", UNSET))

        def _parse_prepared_mass_kg(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        prepared_mass_kg = _parse_prepared_mass_kg(d.pop("prepared_mass_kg", UNSET))

        def _parse_reason(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        reason = _parse_reason(d.pop("reason", UNSET))

        def _parse_volume_m3(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        volume_m3 = _parse_volume_m3(d.pop("volume_m3", UNSET))

        user_object = cls(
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
            created_at=created_at,
            id=id,
            object_key=object_key,
            status=status,
            version=version,
            density_kg_m3=density_kg_m3,
            mass_kg=mass_kg,
            mesh_volume_m3=mesh_volume_m3,
            hull_count=hull_count,
            prepare_job_id=prepare_job_id,
            prepared_at=prepared_at,
            prepared_mass_kg=prepared_mass_kg,
            reason=reason,
            volume_m3=volume_m3,
        )

        user_object.additional_properties = d
        return user_object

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
