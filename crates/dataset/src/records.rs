//! Bounds-checked parsers for the few MCAP records the reader interprets (schema, channel,
//! message, metadata, metadata index). mcap's own parsers (binrw) reserve a string's or map's
//! length from its untrusted u32 prefix before reading it — up to 4 GiB per field, found by the
//! fuzzer — so untrusted record bodies never reach them. Every length here is checked against
//! the bytes actually present before anything is allocated.

use std::collections::BTreeMap;

use crate::{DatasetError, Result};

pub(crate) struct SchemaRec<'a> {
    pub id: u16,
    pub name: &'a str,
    pub encoding: &'a str,
}

pub(crate) struct ChannelRec {
    pub id: u16,
    pub schema_id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub metadata: BTreeMap<String, String>,
}

pub(crate) struct MessageRec<'a> {
    pub channel_id: u16,
    pub sequence: u32,
    pub data: &'a [u8],
}

pub(crate) struct MetadataRec {
    pub name: String,
    pub metadata: BTreeMap<String, String>,
}

pub(crate) struct MetadataIndexRec {
    pub offset: u64,
    pub length: u64,
    pub name: String,
}

/// A cursor over one record body; every read fails cleanly past the end.
struct Cur<'a> {
    buf: &'a [u8],
    opcode: u8,
}

impl<'a> Cur<'a> {
    fn new(opcode: u8, buf: &'a [u8]) -> Self {
        Self { buf, opcode }
    }

    fn err(&self, reason: &'static str) -> DatasetError {
        DatasetError::BadRecord {
            opcode: self.opcode,
            reason,
        }
    }

    fn take(&mut self, n: u64) -> Result<&'a [u8]> {
        if n > self.buf.len() as u64 {
            return Err(self.err("field runs past the end of the record"));
        }
        let (head, rest) = self.buf.split_at(n as usize);
        self.buf = rest;
        Ok(head)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        let bytes = self.take(N as u64)?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        Ok(out)
    }

    fn u16(&mut self) -> Result<u16> {
        self.array().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Result<u32> {
        self.array().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64> {
        self.array().map(u64::from_le_bytes)
    }

    /// u32 length prefix, then that many bytes.
    fn prefixed(&mut self) -> Result<&'a [u8]> {
        let len = self.u32()?;
        self.take(u64::from(len))
    }

    fn str(&mut self) -> Result<&'a str> {
        let bytes = self.prefixed()?;
        std::str::from_utf8(bytes).map_err(|_| self.err("string is not UTF-8"))
    }

    fn string(&mut self) -> Result<String> {
        self.str().map(str::to_owned)
    }

    /// u32 byte length, then (string, string) pairs filling exactly that many bytes.
    fn map(&mut self) -> Result<BTreeMap<String, String>> {
        let mut inner = Cur::new(self.opcode, self.prefixed()?);
        let mut map = BTreeMap::new();
        while !inner.buf.is_empty() {
            let k = inner.string()?;
            let v = inner.string()?;
            if map.insert(k, v).is_some() {
                return Err(self.err("duplicate key in a string map"));
            }
        }
        Ok(map)
    }
}

pub(crate) fn schema(body: &[u8]) -> Result<SchemaRec<'_>> {
    let mut c = Cur::new(mcap::records::op::SCHEMA, body);
    let id = c.u16()?;
    let name = c.str()?;
    let encoding = c.str()?;
    // The schema data (last field) is not needed: the reader decodes with its own types.
    c.prefixed()?;
    Ok(SchemaRec { id, name, encoding })
}

pub(crate) fn channel(body: &[u8]) -> Result<ChannelRec> {
    let mut c = Cur::new(mcap::records::op::CHANNEL, body);
    Ok(ChannelRec {
        id: c.u16()?,
        schema_id: c.u16()?,
        topic: c.string()?,
        message_encoding: c.string()?,
        metadata: c.map()?,
    })
}

pub(crate) fn message(body: &[u8]) -> Result<MessageRec<'_>> {
    let mut c = Cur::new(mcap::records::op::MESSAGE, body);
    let channel_id = c.u16()?;
    let sequence = c.u32()?;
    let _log_time = c.u64()?;
    let _publish_time = c.u64()?;
    Ok(MessageRec {
        channel_id,
        sequence,
        data: c.buf,
    })
}

pub(crate) fn metadata(body: &[u8]) -> Result<MetadataRec> {
    let mut c = Cur::new(mcap::records::op::METADATA, body);
    Ok(MetadataRec {
        name: c.string()?,
        metadata: c.map()?,
    })
}

pub(crate) fn metadata_index(body: &[u8]) -> Result<MetadataIndexRec> {
    let mut c = Cur::new(mcap::records::op::METADATA_INDEX, body);
    Ok(MetadataIndexRec {
        offset: c.u64()?,
        length: c.u64()?,
        name: c.string()?,
    })
}

/// Splits a run of records (`opcode u8, length u64, body`) such as the summary section.
pub(crate) fn split(mut buf: &[u8]) -> impl Iterator<Item = Result<(u8, &[u8])>> {
    std::iter::from_fn(move || {
        if buf.is_empty() {
            return None;
        }
        let mut c = Cur::new(0, buf);
        let item = (|| {
            let opcode = c.array::<1>()?[0];
            c.opcode = opcode;
            let len = c.u64()?;
            Ok((opcode, c.take(len)?))
        })();
        buf = if item.is_ok() { c.buf } else { &[] };
        Some(item)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &str) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s.as_bytes());
        v
    }

    #[test]
    fn metadata_parses_and_huge_prefixes_fail_without_allocating() {
        let mut body = string("dexfly.trajectory");
        let entries = [string("k"), string("v")].concat();
        body.extend_from_slice(&(entries.len() as u32).to_le_bytes());
        body.extend_from_slice(&entries);
        let m = metadata(&body).unwrap();
        assert_eq!(m.name, "dexfly.trajectory");
        assert_eq!(m.metadata["k"], "v");

        // A name claiming 4 GiB in a 20-byte record: an error, not a 4 GiB reservation.
        let mut bad = body.clone();
        bad[..4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            metadata(&bad),
            Err(DatasetError::BadRecord { .. })
        ));
        for cut in 0..body.len() {
            assert!(metadata(&body[..cut]).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn split_stops_at_a_bad_length() {
        let mut run = vec![0x0d, 2, 0, 0, 0, 0, 0, 0, 0, 0xaa, 0xbb];
        run.extend_from_slice(&[0x0d, 0xff, 0xff, 0xff, 0xff, 0, 0, 0, 0]);
        let items: Vec<_> = split(&run).collect();
        assert_eq!(items.len(), 2);
        assert_eq!(items[0].as_ref().unwrap(), &(0x0d, &[0xaa, 0xbb][..]));
        assert!(items[1].is_err());
    }
}
