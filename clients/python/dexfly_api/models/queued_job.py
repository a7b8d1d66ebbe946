from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.job_kind import JobKind
from ..models.job_status import JobStatus
from ..models.stage import Stage
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.job_payload import JobPayload
    from ..models.job_result_type_0 import JobResultType0
    from ..models.new_callback import NewCallback


T = TypeVar("T", bound="QueuedJob")


@_attrs_define
class QueuedJob:
    """A queued job, and with a `callback_url` its delivery and signing secret (shown only here).

    Attributes:
        attempts (int): Claims so far (a lease that expired counts).
        cancel_requested (bool):
        created_at (int):
        id (int):
        kind (JobKind): Job kinds. `replay_seed`, `prepare_object`, `retarget_seed`, `replay_failure` and
            `import` are internal: the server queues one for every uploaded seed, object,
            hand-tracking recording, replayed failure and import.
        max_attempts (int):
        payload (JobPayload):
        progress_done (int):
        progress_total (int):
        status (JobStatus):
        updated_at (int):
        error (None | str | Unset):
        finished_at (int | None | Unset):
        iteration (int | None | Unset): Flywheel iteration of the current stage.
        lease_expires_at (int | None | Unset): Unix ms.
        lease_owner (None | str | Unset):
        result (JobResultType0 | None | Unset): Written on success: figures, `dataset_id`, report paths.
        stage (None | Stage | Unset):
        started_at (int | None | Unset):
        task (None | str | Unset):
        callback (NewCallback | None | Unset):
    """

    attempts: int
    cancel_requested: bool
    created_at: int
    id: int
    kind: JobKind
    max_attempts: int
    payload: JobPayload
    progress_done: int
    progress_total: int
    status: JobStatus
    updated_at: int
    error: None | str | Unset = UNSET
    finished_at: int | None | Unset = UNSET
    iteration: int | None | Unset = UNSET
    lease_expires_at: int | None | Unset = UNSET
    lease_owner: None | str | Unset = UNSET
    result: JobResultType0 | None | Unset = UNSET
    stage: None | Stage | Unset = UNSET
    started_at: int | None | Unset = UNSET
    task: None | str | Unset = UNSET
    callback: NewCallback | None | Unset = UNSET
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        from ..models.job_result_type_0 import JobResultType0
        from ..models.new_callback import NewCallback

        attempts = self.attempts

        cancel_requested = self.cancel_requested

        created_at = self.created_at

        id = self.id

        kind = self.kind.value

        max_attempts = self.max_attempts

        payload = self.payload.to_dict()

        progress_done = self.progress_done

        progress_total = self.progress_total

        status = self.status.value

        updated_at = self.updated_at

        error: None | str | Unset
        if isinstance(self.error, Unset):
            error = UNSET
        else:
            error = self.error

        finished_at: int | None | Unset
        if isinstance(self.finished_at, Unset):
            finished_at = UNSET
        else:
            finished_at = self.finished_at

        iteration: int | None | Unset
        if isinstance(self.iteration, Unset):
            iteration = UNSET
        else:
            iteration = self.iteration

        lease_expires_at: int | None | Unset
        if isinstance(self.lease_expires_at, Unset):
            lease_expires_at = UNSET
        else:
            lease_expires_at = self.lease_expires_at

        lease_owner: None | str | Unset
        if isinstance(self.lease_owner, Unset):
            lease_owner = UNSET
        else:
            lease_owner = self.lease_owner

        result: dict[str, Any] | None | Unset
        if isinstance(self.result, Unset):
            result = UNSET
        elif isinstance(self.result, JobResultType0):
            result = self.result.to_dict()
        else:
            result = self.result

        stage: None | str | Unset
        if isinstance(self.stage, Unset):
            stage = UNSET
        elif isinstance(self.stage, Stage):
            stage = self.stage.value
        else:
            stage = self.stage

        started_at: int | None | Unset
        if isinstance(self.started_at, Unset):
            started_at = UNSET
        else:
            started_at = self.started_at

        task: None | str | Unset
        if isinstance(self.task, Unset):
            task = UNSET
        else:
            task = self.task

        callback: dict[str, Any] | None | Unset
        if isinstance(self.callback, Unset):
            callback = UNSET
        elif isinstance(self.callback, NewCallback):
            callback = self.callback.to_dict()
        else:
            callback = self.callback

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "attempts": attempts,
                "cancel_requested": cancel_requested,
                "created_at": created_at,
                "id": id,
                "kind": kind,
                "max_attempts": max_attempts,
                "payload": payload,
                "progress_done": progress_done,
                "progress_total": progress_total,
                "status": status,
                "updated_at": updated_at,
            }
        )
        if error is not UNSET:
            field_dict["error"] = error
        if finished_at is not UNSET:
            field_dict["finished_at"] = finished_at
        if iteration is not UNSET:
            field_dict["iteration"] = iteration
        if lease_expires_at is not UNSET:
            field_dict["lease_expires_at"] = lease_expires_at
        if lease_owner is not UNSET:
            field_dict["lease_owner"] = lease_owner
        if result is not UNSET:
            field_dict["result"] = result
        if stage is not UNSET:
            field_dict["stage"] = stage
        if started_at is not UNSET:
            field_dict["started_at"] = started_at
        if task is not UNSET:
            field_dict["task"] = task
        if callback is not UNSET:
            field_dict["callback"] = callback

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.job_payload import JobPayload
        from ..models.job_result_type_0 import JobResultType0
        from ..models.new_callback import NewCallback

        d = dict(src_dict)
        attempts = d.pop("attempts")

        cancel_requested = d.pop("cancel_requested")

        created_at = d.pop("created_at")

        id = d.pop("id")

        kind = JobKind(d.pop("kind"))

        max_attempts = d.pop("max_attempts")

        payload = JobPayload.from_dict(d.pop("payload"))

        progress_done = d.pop("progress_done")

        progress_total = d.pop("progress_total")

        status = JobStatus(d.pop("status"))

        updated_at = d.pop("updated_at")

        def _parse_error(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        error = _parse_error(d.pop("error", UNSET))

        def _parse_finished_at(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        finished_at = _parse_finished_at(d.pop("finished_at", UNSET))

        def _parse_iteration(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        iteration = _parse_iteration(d.pop("iteration", UNSET))

        def _parse_lease_expires_at(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        lease_expires_at = _parse_lease_expires_at(d.pop("lease_expires_at", UNSET))

        def _parse_lease_owner(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        lease_owner = _parse_lease_owner(d.pop("lease_owner", UNSET))

        def _parse_result(data: object) -> JobResultType0 | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                result_type_0 = JobResultType0.from_dict(data)

                return result_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(JobResultType0 | None | Unset, data)

        result = _parse_result(d.pop("result", UNSET))

        def _parse_stage(data: object) -> None | Stage | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                stage_type_0 = Stage(data)

                return stage_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Stage | Unset, data)

        stage = _parse_stage(d.pop("stage", UNSET))

        def _parse_started_at(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        started_at = _parse_started_at(d.pop("started_at", UNSET))

        def _parse_task(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        task = _parse_task(d.pop("task", UNSET))

        def _parse_callback(data: object) -> NewCallback | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                callback_type_0 = NewCallback.from_dict(data)

                return callback_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(NewCallback | None | Unset, data)

        callback = _parse_callback(d.pop("callback", UNSET))

        queued_job = cls(
            attempts=attempts,
            cancel_requested=cancel_requested,
            created_at=created_at,
            id=id,
            kind=kind,
            max_attempts=max_attempts,
            payload=payload,
            progress_done=progress_done,
            progress_total=progress_total,
            status=status,
            updated_at=updated_at,
            error=error,
            finished_at=finished_at,
            iteration=iteration,
            lease_expires_at=lease_expires_at,
            lease_owner=lease_owner,
            result=result,
            stage=stage,
            started_at=started_at,
            task=task,
            callback=callback,
        )

        queued_job.additional_properties = d
        return queued_job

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
