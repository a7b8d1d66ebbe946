from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.job import Job


T = TypeVar("T", bound="ImportAccepted")


@_attrs_define
class ImportAccepted:
    """An accepted import: its job and what the headers said.

    Attributes:
        dexfly_meta (bool): Written by this project's exports: each episode's own metadata is restored.
        episodes (int):
        features (list[str]): The features that will be imported.
        format_ (str): `lerobot` or `hdf5`.
        frames (int):
        ignored (list[str]): Features that will not be, with why (camera frames: exports render them again).
        job (Job): A job as the API shows it.
        task (str):
    """

    dexfly_meta: bool
    episodes: int
    features: list[str]
    format_: str
    frames: int
    ignored: list[str]
    job: Job
    task: str
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        dexfly_meta = self.dexfly_meta

        episodes = self.episodes

        features = self.features

        format_ = self.format_

        frames = self.frames

        ignored = self.ignored

        job = self.job.to_dict()

        task = self.task

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "dexfly_meta": dexfly_meta,
                "episodes": episodes,
                "features": features,
                "format": format_,
                "frames": frames,
                "ignored": ignored,
                "job": job,
                "task": task,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.job import Job

        d = dict(src_dict)
        dexfly_meta = d.pop("dexfly_meta")

        episodes = d.pop("episodes")

        features = cast(list[str], d.pop("features"))

        format_ = d.pop("format")

        frames = d.pop("frames")

        ignored = cast(list[str], d.pop("ignored"))

        job = Job.from_dict(d.pop("job"))

        task = d.pop("task")

        import_accepted = cls(
            dexfly_meta=dexfly_meta,
            episodes=episodes,
            features=features,
            format_=format_,
            frames=frames,
            ignored=ignored,
            job=job,
            task=task,
        )

        import_accepted.additional_properties = d
        return import_accepted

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
