//! The SQLite (`.db3`) storage of a bag: tables `topics(id, name, type, serialization_format,
//! …)` and `messages(id, topic_id, timestamp, data)`.

use std::path::Path;

use rusqlite::{Connection, OpenFlags};

use crate::bag_message::{in_range, BagMessage, Flow, TimeRange, TopicInfo};
use crate::RosError;

fn sql_err(path: &Path) -> impl Fn(rusqlite::Error) -> RosError + '_ {
    move |e| RosError::Sqlite {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn open(path: &Path) -> Result<Connection, RosError> {
    crate::bag_message::check_regular_file(path)?;
    Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(sql_err(path))
}

pub(crate) fn topics(path: &Path) -> Result<(Vec<TopicInfo>, Option<u64>), RosError> {
    let db = open(path)?;
    let e = sql_err(path);
    let mut stmt = db
        .prepare(
            "SELECT t.name, t.type, COUNT(m.id) FROM topics t \
             LEFT JOIN messages m ON m.topic_id = t.id GROUP BY t.id ORDER BY t.name",
        )
        .map_err(&e)?;
    let rows = stmt
        .query_map([], |r| {
            Ok(TopicInfo {
                name: r.get(0)?,
                type_name: r.get(1)?,
                message_count: r.get::<_, i64>(2)?.max(0) as u64,
            })
        })
        .map_err(&e)?;
    let topics = rows.collect::<Result<Vec<_>, _>>().map_err(&e)?;
    let start: Option<i64> = db
        .query_row("SELECT MIN(timestamp) FROM messages", [], |r| r.get(0))
        .map_err(&e)?;
    Ok((topics, start.map(|s| s.max(0) as u64)))
}

pub(crate) fn messages<E: From<RosError>>(
    path: &Path,
    topic: &str,
    range: TimeRange,
    index: &mut u64,
    visit: &mut impl FnMut(BagMessage<'_>) -> Result<Flow, E>,
) -> Result<Flow, E> {
    let db = open(path)?;
    let e = sql_err(path);
    let mut stmt = db
        .prepare(
            "SELECT m.timestamp, m.data FROM messages m JOIN topics t ON m.topic_id = t.id \
             WHERE t.name = ?1 ORDER BY m.timestamp, m.id",
        )
        .map_err(&e)?;
    let mut rows = stmt.query([topic]).map_err(&e)?;
    while let Some(row) = rows.next().map_err(&e)? {
        let i = *index;
        *index += 1;
        let t: i64 = row.get(0).map_err(&e)?;
        let t = t.max(0) as u64;
        if !in_range(&range, t) {
            continue;
        }
        let data = row.get_ref(1).map_err(&e)?;
        let data = data.as_blob().map_err(|err| RosError::Sqlite {
            path: path.to_path_buf(),
            message: format!("topic {topic} message {i}: data is not a blob: {err}"),
        })?;
        let flow = visit(BagMessage {
            topic,
            index: i,
            log_time_ns: t,
            data,
        })?;
        if flow == Flow::Stop {
            return Ok(Flow::Stop);
        }
    }
    Ok(Flow::Continue)
}
