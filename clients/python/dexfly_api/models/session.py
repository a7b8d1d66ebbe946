from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar

from attrs import define as _attrs_define
from attrs import field as _attrs_field

if TYPE_CHECKING:
    from ..models.job import Job


T = TypeVar("T", bound="Session")


@_attrs_define
class Session:
    """A live session: its job and the socket the browser opens.

    Attributes:
        browser_attached (bool):
        id (int):
        job (Job): A job as the API shows it.
        socket (str): The browser's WebSocket (add `?token=…`).
        worker_attached (bool):
    """

    browser_attached: bool
    id: int
    job: Job
    socket: str
    worker_attached: bool
    additional_properties: dict[str, Any] = _attrs_field(init=False, factory=dict)

    def to_dict(self) -> dict[str, Any]:
        browser_attached = self.browser_attached

        id = self.id

        job = self.job.to_dict()

        socket = self.socket

        worker_attached = self.worker_attached

        field_dict: dict[str, Any] = {}
        field_dict.update(self.additional_properties)
        field_dict.update(
            {
                "browser_attached": browser_attached,
                "id": id,
                "job": job,
                "socket": socket,
                "worker_attached": worker_attached,
            }
        )

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.job import Job

        d = dict(src_dict)
        browser_attached = d.pop("browser_attached")

        id = d.pop("id")

        job = Job.from_dict(d.pop("job"))

        socket = d.pop("socket")

        worker_attached = d.pop("worker_attached")

        session = cls(
            browser_attached=browser_attached,
            id=id,
            job=job,
            socket=socket,
            worker_attached=worker_attached,
        )

        session.additional_properties = d
        return session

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
