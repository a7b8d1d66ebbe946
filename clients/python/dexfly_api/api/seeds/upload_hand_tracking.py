from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.error_body import ErrorBody
from ...models.job import Job
from ...models.recording_form import RecordingForm
from ...models.upload_hand_tracking_format import UploadHandTrackingFormat
from ...models.upload_hand_tracking_task import UploadHandTrackingTask
from ...types import UNSET, Response, Unset


def _get_kwargs(
    *,
    body: str | RecordingForm | Unset = UNSET,
    task: UploadHandTrackingTask | Unset = UNSET,
    format_: UploadHandTrackingFormat | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    scale: float | Unset = UNSET,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    params: dict[str, Any] = {}

    json_task: str | Unset = UNSET
    if not isinstance(task, Unset):
        json_task = task.value

    params["task"] = json_task

    json_format_: str | Unset = UNSET
    if not isinstance(format_, Unset):
        json_format_ = format_.value

    params["format"] = json_format_

    params["object"] = object_

    params["env"] = env

    params["pose"] = pose

    params["scale"] = scale

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/api/v1/seeds/hand-tracking",
        "params": params,
    }

    if isinstance(body, str):
        _kwargs["json"] = body

        headers["Content-Type"] = "application/json"
    if isinstance(body, RecordingForm):
        _kwargs["files"] = body.to_multipart()

        headers["Content-Type"] = "multipart/form-data; boundary=+++"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | Job | None:
    if response.status_code == 202:
        response_202 = Job.from_dict(response.json())

        return response_202

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = ErrorBody.from_dict(response.json())

        return response_401

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 413:
        response_413 = ErrorBody.from_dict(response.json())

        return response_413

    if response.status_code == 415:
        response_415 = ErrorBody.from_dict(response.json())

        return response_415

    if response.status_code == 422:
        response_422 = ErrorBody.from_dict(response.json())

        return response_422

    if response.status_code == 429:
        response_429 = ErrorBody.from_dict(response.json())

        return response_429

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if response.status_code == 507:
        response_507 = ErrorBody.from_dict(response.json())

        return response_507

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[ErrorBody | Job]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: str | RecordingForm | Unset = UNSET,
    task: UploadHandTrackingTask | Unset = UNSET,
    format_: UploadHandTrackingFormat | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    scale: float | Unset = UNSET,
) -> Response[ErrorBody | Job]:
    """Upload a hand-tracking recording; a worker retargets it into a seed.

    Args:
        task (UploadHandTrackingTask | Unset):
        format_ (UploadHandTrackingFormat | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        scale (float | Unset):
        body (str):
        body (RecordingForm): The multipart form of a recording upload (the schema only).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | Job]
    """

    kwargs = _get_kwargs(
        body=body,
        task=task,
        format_=format_,
        object_=object_,
        env=env,
        pose=pose,
        scale=scale,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient,
    body: str | RecordingForm | Unset = UNSET,
    task: UploadHandTrackingTask | Unset = UNSET,
    format_: UploadHandTrackingFormat | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    scale: float | Unset = UNSET,
) -> ErrorBody | Job | None:
    """Upload a hand-tracking recording; a worker retargets it into a seed.

    Args:
        task (UploadHandTrackingTask | Unset):
        format_ (UploadHandTrackingFormat | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        scale (float | Unset):
        body (str):
        body (RecordingForm): The multipart form of a recording upload (the schema only).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | Job
    """

    return sync_detailed(
        client=client,
        body=body,
        task=task,
        format_=format_,
        object_=object_,
        env=env,
        pose=pose,
        scale=scale,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: str | RecordingForm | Unset = UNSET,
    task: UploadHandTrackingTask | Unset = UNSET,
    format_: UploadHandTrackingFormat | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    scale: float | Unset = UNSET,
) -> Response[ErrorBody | Job]:
    """Upload a hand-tracking recording; a worker retargets it into a seed.

    Args:
        task (UploadHandTrackingTask | Unset):
        format_ (UploadHandTrackingFormat | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        scale (float | Unset):
        body (str):
        body (RecordingForm): The multipart form of a recording upload (the schema only).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | Job]
    """

    kwargs = _get_kwargs(
        body=body,
        task=task,
        format_=format_,
        object_=object_,
        env=env,
        pose=pose,
        scale=scale,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient,
    body: str | RecordingForm | Unset = UNSET,
    task: UploadHandTrackingTask | Unset = UNSET,
    format_: UploadHandTrackingFormat | Unset = UNSET,
    object_: str | Unset = UNSET,
    env: int | Unset = UNSET,
    pose: int | Unset = UNSET,
    scale: float | Unset = UNSET,
) -> ErrorBody | Job | None:
    """Upload a hand-tracking recording; a worker retargets it into a seed.

    Args:
        task (UploadHandTrackingTask | Unset):
        format_ (UploadHandTrackingFormat | Unset):
        object_ (str | Unset):
        env (int | Unset):
        pose (int | Unset):
        scale (float | Unset):
        body (str):
        body (RecordingForm): The multipart form of a recording upload (the schema only).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | Job
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
            task=task,
            format_=format_,
            object_=object_,
            env=env,
            pose=pose,
            scale=scale,
        )
    ).parsed
