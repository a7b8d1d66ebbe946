from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

from ..models.code import Code

T = TypeVar("T", bound="ErrorBody")


@_attrs_define
class ErrorBody:
    """The JSON body of every error response.

    Attributes:
        code (Code): The error codes, each with the HTTP status it comes with: `bad_request` 400, `unauthorized` 401,
            `not_found` 404, `request_timeout` 408, `job_finished` 409, `run_not_finished` 409, `session_ended` 409,
            `dataset_in_use` 409, `payload_too_large` 413, `unsupported_media_type` 415, `truncated_file` 422, `not_mcap`
            422, `invalid_trajectory` 422, `task_mismatch` 422, `unknown_task` 422, `unsupported_kind` 422, `unknown_preset`
            422, `unknown_seed` 422, `unknown_job` 422, `unknown_dataset` 422, `invalid_overrides` 422, `unsupported_format`
            422, `empty_dataset` 422, `unknown_camera` 422, `step_out_of_range` 422, `not_renderable` 422, `invalid_mesh`
            422, `object_out_of_scale` 422, `zero_volume` 422, `invalid_object` 422, `invalid_recording` 422,
            `invalid_callback` 422, `invalid_derivation` 422, `empty_selection` 422, `import_mismatch` 422, `invalid_import`
            422, `too_many_requests` 429, `internal` 500, `no_live_worker` 503, `insufficient_storage` 507.
        message (str):
    """

    code: Code
    message: str
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        code = self.code.value

        message = self.message

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "code": code,
                "message": message,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        code = Code(d.pop("code"))

        message = d.pop("message")

        error_body = cls(
            code=code,
            message=message,
        )

        error_body.additional_properties = d
        return error_body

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
