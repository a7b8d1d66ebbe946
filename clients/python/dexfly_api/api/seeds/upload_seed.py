from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.error_body import ErrorBody
from ...models.seed import Seed
from ...models.upload_form import UploadForm
from ...models.upload_seed_task import UploadSeedTask
from ...types import UNSET, File, Response, Unset


def _get_kwargs(
    *,
    body: File | UploadForm | Unset = UNSET,
    task: UploadSeedTask | Unset = UNSET,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    params: dict[str, Any] = {}

    json_task: str | Unset = UNSET
    if not isinstance(task, Unset):
        json_task = task.value

    params["task"] = json_task

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/api/v1/seeds",
        "params": params,
    }

    if isinstance(body, File):
        _kwargs["content"] = body.payload
        headers["Content-Type"] = "application/octet-stream"
    if isinstance(body, UploadForm):
        _kwargs["files"] = body.to_multipart()

        headers["Content-Type"] = "multipart/form-data; boundary=+++"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | Seed | None:
    if response.status_code == 201:
        response_201 = Seed.from_dict(response.json())

        return response_201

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
) -> Response[ErrorBody | Seed]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: File | UploadForm | Unset = UNSET,
    task: UploadSeedTask | Unset = UNSET,
) -> Response[ErrorBody | Seed]:
    """Upload a seed demonstration (MCAP).

    Args:
        task (UploadSeedTask | Unset):
        body (File):
        body (UploadForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | Seed]
    """

    kwargs = _get_kwargs(
        body=body,
        task=task,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient,
    body: File | UploadForm | Unset = UNSET,
    task: UploadSeedTask | Unset = UNSET,
) -> ErrorBody | Seed | None:
    """Upload a seed demonstration (MCAP).

    Args:
        task (UploadSeedTask | Unset):
        body (File):
        body (UploadForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | Seed
    """

    return sync_detailed(
        client=client,
        body=body,
        task=task,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: File | UploadForm | Unset = UNSET,
    task: UploadSeedTask | Unset = UNSET,
) -> Response[ErrorBody | Seed]:
    """Upload a seed demonstration (MCAP).

    Args:
        task (UploadSeedTask | Unset):
        body (File):
        body (UploadForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | Seed]
    """

    kwargs = _get_kwargs(
        body=body,
        task=task,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient,
    body: File | UploadForm | Unset = UNSET,
    task: UploadSeedTask | Unset = UNSET,
) -> ErrorBody | Seed | None:
    """Upload a seed demonstration (MCAP).

    Args:
        task (UploadSeedTask | Unset):
        body (File):
        body (UploadForm): The multipart form of an upload (the schema only: the handler reads the
            form as a stream).

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | Seed
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
            task=task,
        )
    ).parsed
