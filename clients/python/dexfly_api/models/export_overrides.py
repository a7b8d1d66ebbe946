from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.export_format import ExportFormat
from ..types import UNSET, Unset

T = TypeVar("T", bound="ExportOverrides")


@_attrs_define
class ExportOverrides:
    """The overrides of an `export` job: which stored dataset, in which format. The worker writes
    `data/exports/dataset-<dataset_id>-<format>/` (published by one rename when complete); the
    server streams it from `GET /datasets/{id}/archive?format=`, which queues this job when the
    export does not exist yet.

        Attributes:
            dataset_id (int): The dataset (`/datasets/{id}`).
            format_ (ExportFormat): An export format of `dexfly export` and `/datasets/{id}/archive?format=`.
            cameras (list[str] | Unset): Cameras rendered into the export (`observation.images.<camera>` in LeRobot,
                `obs/<camera>_image` and `_depth` in HDF5); empty or absent = state only.
            image_size (int | None | Unset): Camera image width and height in pixels (default 224), with `cameras`.
    """

    dataset_id: int
    format_: ExportFormat
    cameras: list[str] | Unset = UNSET
    image_size: int | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        dataset_id = self.dataset_id

        format_ = self.format_.value

        cameras: list[str] | Unset = UNSET
        if not isinstance(self.cameras, Unset):
            cameras = self.cameras

        image_size: int | None | Unset
        if isinstance(self.image_size, Unset):
            image_size = UNSET
        else:
            image_size = self.image_size

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "dataset_id": dataset_id,
                "format": format_,
            }
        )
        if cameras is not UNSET:
            field_dict["cameras"] = cameras
        if image_size is not UNSET:
            field_dict["image_size"] = image_size

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        dataset_id = d.pop("dataset_id")

        format_ = ExportFormat(d.pop("format"))

        cameras = cast(list[str], d.pop("cameras", UNSET))

        def _parse_image_size(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        image_size = _parse_image_size(d.pop("image_size", UNSET))

        export_overrides = cls(
            dataset_id=dataset_id,
            format_=format_,
            cameras=cameras,
            image_size=image_size,
        )

        return export_overrides
