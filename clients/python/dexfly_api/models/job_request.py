from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.job_kind import JobKind
from ..models.job_request_preset_type_1 import JobRequestPresetType1
from ..models.job_request_preset_type_2_type_1 import JobRequestPresetType2Type1
from ..models.job_request_preset_type_3_type_1 import JobRequestPresetType3Type1
from ..models.job_request_task import JobRequestTask
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.augment_overrides import AugmentOverrides
    from ..models.baseline_overrides import BaselineOverrides
    from ..models.evaluate_overrides import EvaluateOverrides
    from ..models.export_overrides import ExportOverrides
    from ..models.flywheel_overrides import FlywheelOverrides


T = TypeVar("T", bound="JobRequest")


@_attrs_define
class JobRequest:
    """A job request.

    Attributes:
        kind (JobKind): Job kinds. `replay_seed`, `prepare_object`, `retarget_seed`, `replay_failure` and
            `import` are internal: the server queues one for every uploaded seed, object,
            hand-tracking recording, replayed failure and import.
        task (JobRequestTask):
        callback_secret (None | str | Unset): The HMAC-SHA256 key of the callback's `X-Dexfly-Signature` (16–256
            printable ASCII
            characters); without it one is made and shown once, in this request's answer.
        callback_url (None | str | Unset): An `http://` or `https://` URL that the server POSTs a signed JSON summary to
            when the
            job ends (succeeded, failed or canceled), retrying with backoff (docs/callbacks.md).
        max_attempts (int | None | Unset): Claims allowed before a job whose worker keeps dying is failed (default 3,
            kept within
            1..=20).
        overrides (AugmentOverrides | BaselineOverrides | EvaluateOverrides | ExportOverrides | FlywheelOverrides | None
            | Unset): The fields of the kind's overrides: AugmentOverrides (augment), FlywheelOverrides (flywheel),
            BaselineOverrides (baseline, required), EvaluateOverrides (evaluate, required) or ExportOverrides (export,
            required).
        preset (JobRequestPresetType1 | JobRequestPresetType2Type1 | JobRequestPresetType3Type1 | None | Unset):
        seed_ids (list[int] | Unset):
    """

    kind: JobKind
    task: JobRequestTask
    callback_secret: None | str | Unset = UNSET
    callback_url: None | str | Unset = UNSET
    max_attempts: int | None | Unset = UNSET
    overrides: (
        AugmentOverrides
        | BaselineOverrides
        | EvaluateOverrides
        | ExportOverrides
        | FlywheelOverrides
        | None
        | Unset
    ) = UNSET
    preset: (
        JobRequestPresetType1
        | JobRequestPresetType2Type1
        | JobRequestPresetType3Type1
        | None
        | Unset
    ) = UNSET
    seed_ids: list[int] | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        from ..models.augment_overrides import AugmentOverrides
        from ..models.baseline_overrides import BaselineOverrides
        from ..models.evaluate_overrides import EvaluateOverrides
        from ..models.export_overrides import ExportOverrides
        from ..models.flywheel_overrides import FlywheelOverrides

        kind = self.kind.value

        task = self.task.value

        callback_secret: None | str | Unset
        if isinstance(self.callback_secret, Unset):
            callback_secret = UNSET
        else:
            callback_secret = self.callback_secret

        callback_url: None | str | Unset
        if isinstance(self.callback_url, Unset):
            callback_url = UNSET
        else:
            callback_url = self.callback_url

        max_attempts: int | None | Unset
        if isinstance(self.max_attempts, Unset):
            max_attempts = UNSET
        else:
            max_attempts = self.max_attempts

        overrides: dict[str, Any] | None | Unset
        if isinstance(self.overrides, Unset):
            overrides = UNSET
        elif (
            isinstance(self.overrides, AugmentOverrides)
            or isinstance(self.overrides, FlywheelOverrides)
            or isinstance(self.overrides, BaselineOverrides)
            or isinstance(self.overrides, EvaluateOverrides)
            or isinstance(self.overrides, ExportOverrides)
        ):
            overrides = self.overrides.to_dict()
        else:
            overrides = self.overrides

        preset: None | str | Unset
        if isinstance(self.preset, Unset):
            preset = UNSET
        elif (
            isinstance(self.preset, JobRequestPresetType1)
            or isinstance(self.preset, JobRequestPresetType2Type1)
            or isinstance(self.preset, JobRequestPresetType3Type1)
        ):
            preset = self.preset.value
        else:
            preset = self.preset

        seed_ids: list[int] | Unset = UNSET
        if not isinstance(self.seed_ids, Unset):
            seed_ids = self.seed_ids

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "kind": kind,
                "task": task,
            }
        )
        if callback_secret is not UNSET:
            field_dict["callback_secret"] = callback_secret
        if callback_url is not UNSET:
            field_dict["callback_url"] = callback_url
        if max_attempts is not UNSET:
            field_dict["max_attempts"] = max_attempts
        if overrides is not UNSET:
            field_dict["overrides"] = overrides
        if preset is not UNSET:
            field_dict["preset"] = preset
        if seed_ids is not UNSET:
            field_dict["seed_ids"] = seed_ids

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.augment_overrides import AugmentOverrides
        from ..models.baseline_overrides import BaselineOverrides
        from ..models.evaluate_overrides import EvaluateOverrides
        from ..models.export_overrides import ExportOverrides
        from ..models.flywheel_overrides import FlywheelOverrides

        d = dict(src_dict)
        kind = JobKind(d.pop("kind"))

        task = JobRequestTask(d.pop("task"))

        def _parse_callback_secret(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        callback_secret = _parse_callback_secret(d.pop("callback_secret", UNSET))

        def _parse_callback_url(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        callback_url = _parse_callback_url(d.pop("callback_url", UNSET))

        def _parse_max_attempts(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        max_attempts = _parse_max_attempts(d.pop("max_attempts", UNSET))

        def _parse_overrides(
            data: object,
        ) -> (
            AugmentOverrides
            | BaselineOverrides
            | EvaluateOverrides
            | ExportOverrides
            | FlywheelOverrides
            | None
            | Unset
        ):
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                overrides_type_1 = AugmentOverrides.from_dict(data)

                return overrides_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                overrides_type_2 = FlywheelOverrides.from_dict(data)

                return overrides_type_2
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                overrides_type_3 = BaselineOverrides.from_dict(data)

                return overrides_type_3
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                overrides_type_4 = EvaluateOverrides.from_dict(data)

                return overrides_type_4
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                overrides_type_5 = ExportOverrides.from_dict(data)

                return overrides_type_5
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(
                AugmentOverrides
                | BaselineOverrides
                | EvaluateOverrides
                | ExportOverrides
                | FlywheelOverrides
                | None
                | Unset,
                data,
            )

        overrides = _parse_overrides(d.pop("overrides", UNSET))

        def _parse_preset(
            data: object,
        ) -> (
            JobRequestPresetType1
            | JobRequestPresetType2Type1
            | JobRequestPresetType3Type1
            | None
            | Unset
        ):
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, str):
                    raise TypeError()
                preset_type_1 = JobRequestPresetType1(data)

                return preset_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, str):
                    raise TypeError()
                preset_type_2_type_1 = JobRequestPresetType2Type1(data)

                return preset_type_2_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            try:
                if not isinstance(data, str):
                    raise TypeError()
                preset_type_3_type_1 = JobRequestPresetType3Type1(data)

                return preset_type_3_type_1
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(
                JobRequestPresetType1
                | JobRequestPresetType2Type1
                | JobRequestPresetType3Type1
                | None
                | Unset,
                data,
            )

        preset = _parse_preset(d.pop("preset", UNSET))

        seed_ids = cast(list[int], d.pop("seed_ids", UNSET))

        job_request = cls(
            kind=kind,
            task=task,
            callback_secret=callback_secret,
            callback_url=callback_url,
            max_attempts=max_attempts,
            overrides=overrides,
            preset=preset,
            seed_ids=seed_ids,
        )

        return job_request
