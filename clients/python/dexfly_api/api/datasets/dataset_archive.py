from http import HTTPStatus
from io import BytesIO
from typing import Any, cast
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.dataset_archive_format import DatasetArchiveFormat
from ...models.error_body import ErrorBody
from ...models.job import Job
from ...types import UNSET, File, Response, Unset


def _get_kwargs(
    id: int,
    *,
    format_: DatasetArchiveFormat | Unset = UNSET,
    cameras: str | Unset = UNSET,
    image_size: int | Unset = UNSET,
) -> dict[str, Any]:

    params: dict[str, Any] = {}

    json_format_: str | Unset = UNSET
    if not isinstance(format_, Unset):
        json_format_ = format_.value

    params["format"] = json_format_

    params["cameras"] = cameras

    params["image_size"] = image_size

    params = {k: v for k, v in params.items() if v is not UNSET and v is not None}

    _kwargs: dict[str, Any] = {
        "method": "get",
        "url": "/api/v1/datasets/{id}/archive".format(
            id=quote(str(id), safe=""),
        ),
        "params": params,
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Any | ErrorBody | File | Job | None:
    if response.status_code == 200:
        response_200 = File(payload=BytesIO(response.content))

        return response_200

    if response.status_code == 202:
        response_202 = Job.from_dict(response.json())

        return response_202

    if response.status_code == 206:
        response_206 = cast(Any, None)
        return response_206

    if response.status_code == 304:
        response_304 = cast(Any, None)
        return response_304

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 404:
        response_404 = ErrorBody.from_dict(response.json())

        return response_404

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 416:
        response_416 = cast(Any, None)
        return response_416

    if response.status_code == 422:
        response_422 = ErrorBody.from_dict(response.json())

        return response_422

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[Any | ErrorBody | File | Job]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    format_: DatasetArchiveFormat | Unset = UNSET,
    cameras: str | Unset = UNSET,
    image_size: int | Unset = UNSET,
) -> Response[Any | ErrorBody | File | Job]:
    """The whole dataset as one streamed tar: `dataset.json` (the records) and `trajectories/*.mcap`
    (byte ranges and a strong ETag, so an interrupted download resumes);
    or, with `format=lerobot|hdf5`, its export. An export is built once by an `export` job of
    the worker and kept under `data/exports/` (a stored dataset never changes): until it exists
    the answer is 202 with that job (queued by the first request, joined by later ones); ask
    again when it has succeeded.

    Args:
        id (int):
        format_ (DatasetArchiveFormat | Unset):
        cameras (str | Unset):
        image_size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | ErrorBody | File | Job]
    """

    kwargs = _get_kwargs(
        id=id,
        format_=format_,
        cameras=cameras,
        image_size=image_size,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    format_: DatasetArchiveFormat | Unset = UNSET,
    cameras: str | Unset = UNSET,
    image_size: int | Unset = UNSET,
) -> Any | ErrorBody | File | Job | None:
    """The whole dataset as one streamed tar: `dataset.json` (the records) and `trajectories/*.mcap`
    (byte ranges and a strong ETag, so an interrupted download resumes);
    or, with `format=lerobot|hdf5`, its export. An export is built once by an `export` job of
    the worker and kept under `data/exports/` (a stored dataset never changes): until it exists
    the answer is 202 with that job (queued by the first request, joined by later ones); ask
    again when it has succeeded.

    Args:
        id (int):
        format_ (DatasetArchiveFormat | Unset):
        cameras (str | Unset):
        image_size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | ErrorBody | File | Job
    """

    return sync_detailed(
        id=id,
        client=client,
        format_=format_,
        cameras=cameras,
        image_size=image_size,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    format_: DatasetArchiveFormat | Unset = UNSET,
    cameras: str | Unset = UNSET,
    image_size: int | Unset = UNSET,
) -> Response[Any | ErrorBody | File | Job]:
    """The whole dataset as one streamed tar: `dataset.json` (the records) and `trajectories/*.mcap`
    (byte ranges and a strong ETag, so an interrupted download resumes);
    or, with `format=lerobot|hdf5`, its export. An export is built once by an `export` job of
    the worker and kept under `data/exports/` (a stored dataset never changes): until it exists
    the answer is 202 with that job (queued by the first request, joined by later ones); ask
    again when it has succeeded.

    Args:
        id (int):
        format_ (DatasetArchiveFormat | Unset):
        cameras (str | Unset):
        image_size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[Any | ErrorBody | File | Job]
    """

    kwargs = _get_kwargs(
        id=id,
        format_=format_,
        cameras=cameras,
        image_size=image_size,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient | Client,
    format_: DatasetArchiveFormat | Unset = UNSET,
    cameras: str | Unset = UNSET,
    image_size: int | Unset = UNSET,
) -> Any | ErrorBody | File | Job | None:
    """The whole dataset as one streamed tar: `dataset.json` (the records) and `trajectories/*.mcap`
    (byte ranges and a strong ETag, so an interrupted download resumes);
    or, with `format=lerobot|hdf5`, its export. An export is built once by an `export` job of
    the worker and kept under `data/exports/` (a stored dataset never changes): until it exists
    the answer is 202 with that job (queued by the first request, joined by later ones); ask
    again when it has succeeded.

    Args:
        id (int):
        format_ (DatasetArchiveFormat | Unset):
        cameras (str | Unset):
        image_size (int | Unset):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Any | ErrorBody | File | Job
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
            format_=format_,
            cameras=cameras,
            image_size=image_size,
        )
    ).parsed
