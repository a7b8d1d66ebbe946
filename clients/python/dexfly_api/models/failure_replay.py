from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.failure import Failure
    from ..models.job import Job


T = TypeVar("T", bound="FailureReplay")


@_attrs_define
class FailureReplay:
    """A failure's replay: ready (`replay` is the viewer's URL) or a job simulating it again.

    Attributes:
        failure (Failure): A stored failure.
        job (Job | None | Unset):
        replay (None | str | Unset): `/api/v1/failures/{id}/replay` once the trajectory is there.
    """

    failure: Failure
    job: Job | None | Unset = UNSET
    replay: None | str | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.job import Job

        failure = self.failure.to_dict()

        job: dict[str, Any] | None | Unset
        if isinstance(self.job, Unset):
            job = UNSET
        elif isinstance(self.job, Job):
            job = self.job.to_dict()
        else:
            job = self.job

        replay: None | str | Unset
        if isinstance(self.replay, Unset):
            replay = UNSET
        else:
            replay = self.replay

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "failure": failure,
            }
        )
        if job is not UNSET:
            field_dict["job"] = job
        if replay is not UNSET:
            field_dict["replay"] = replay

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.failure import Failure
        from ..models.job import Job

        d = dict(src_dict)
        failure = Failure.from_dict(d.pop("failure"))

        def _parse_job(data: object) -> Job | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                job_type_0 = Job.from_dict(data)

                return job_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(Job | None | Unset, data)

        job = _parse_job(d.pop("job", UNSET))

        def _parse_replay(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        replay = _parse_replay(d.pop("replay", UNSET))

        failure_replay = cls(
            failure=failure,
            job=job,
            replay=replay,
        )

        failure_replay.additional_properties = d
        return failure_replay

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
