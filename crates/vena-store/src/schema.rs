//! The schema and its migrations. Version N is reached by applying, in order, every script
//! after the database's `user_version`; each runs in its own transaction.

/// Migration scripts; index i takes the database from version i to i + 1.
pub const MIGRATIONS: [&str; 5] = [
    // 1: trials and their samples.
    "CREATE TABLE trials (
        id INTEGER PRIMARY KEY,
        started_at TEXT NOT NULL,
        finished_at TEXT,
        status TEXT NOT NULL CHECK (status IN ('running', 'complete', 'interrupted')),
        pid INTEGER,
        kind TEXT NOT NULL,
        label TEXT,
        profile TEXT,
        config_json TEXT NOT NULL,
        outcome TEXT,
        metrics_json TEXT
    );
    CREATE TABLE samples (
        trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
        seq INTEGER NOT NULL,
        t_s REAL NOT NULL,
        depth_mm REAL,
        fz_n REAL NOT NULL,
        phase TEXT,
        PRIMARY KEY (trial_id, seq)
    ) WITHOUT ROWID;",
    // 2: events (detection, stop, rest, abort ...) and the software version of each trial.
    "CREATE TABLE events (
        trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
        t_s REAL NOT NULL,
        kind TEXT NOT NULL,
        detail_json TEXT
    );
    CREATE INDEX events_by_trial ON events (trial_id, t_s);
    ALTER TABLE trials ADD COLUMN software_version TEXT;",
    // 3: the rest of each sample, where the recorder has it: the wrench's other axes, the feed
    // axis's position and the velocity commanded (issue 14: the MCAP export's channels).
    "ALTER TABLE samples ADD COLUMN fx_n REAL;
    ALTER TABLE samples ADD COLUMN fy_n REAL;
    ALTER TABLE samples ADD COLUMN tx_nmm REAL;
    ALTER TABLE samples ADD COLUMN ty_nmm REAL;
    ALTER TABLE samples ADD COLUMN tz_nmm REAL;
    ALTER TABLE samples ADD COLUMN axis_mm REAL;
    ALTER TABLE samples ADD COLUMN command_mm_s REAL;",
    // 4: the typed records (`crate::record`). Each event's detail becomes the whole event, in
    // its one shape (`{"kind": "stop", "t_s": .., "reason": {"kind": "vessel_entered"}}`); a
    // cohort attempt's config names its detector (`default` was `sudden-drop` when it was
    // recorded) and leaves out the rate it did not record (`rate_hz: null`); the metrics keep
    // the summary only (the front-end's own keys, already in the config or the trial's row,
    // go) and say the outcome; an import's empty metrics become none.
    "UPDATE events SET detail_json = json_object('kind', kind, 't_s', t_s, 'reason', json(detail_json))
        WHERE kind IN ('stop', 'abort') AND detail_json IS NOT NULL;
    UPDATE events SET detail_json = json_set(detail_json, '$.kind', kind, '$.t_s', t_s)
        WHERE kind IN ('contact', 'rest', 'detection') AND detail_json IS NOT NULL;
    UPDATE trials SET config_json = json_set(config_json, '$.detector', 'sudden-drop')
        WHERE json_extract(config_json, '$.detector') = 'default';
    UPDATE trials SET config_json = json_remove(config_json, '$.rate_hz')
        WHERE json_type(config_json, '$.rate_hz') = 'null';
    UPDATE trials SET config_json = json_remove(config_json, '$.response_s')
        WHERE json_type(config_json, '$.response_s') = 'null';
    UPDATE trials SET metrics_json = NULL WHERE metrics_json = '{}';
    UPDATE trials SET metrics_json = json_set(
            json_remove(metrics_json, '$.profile', '$.seed', '$.detector', '$.rate_hz',
                '$.trial_id', '$.trace_csv', '$.force_svg', '$.sensor', '$.feed',
                '$.realtime', '$.stop_detail', '$.recorded', '$.record_error'),
            '$.outcome', outcome)
        WHERE metrics_json IS NOT NULL;",
    // 5: the confirmation channel's readings (issue 27: the tip's impedance on its own MCAP
    // topic, and in the report's figure), each with its verdict, at the channel's own rate.
    "CREATE TABLE readings (
        trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
        t_s REAL NOT NULL,
        impedance_ohm REAL,
        verdict TEXT NOT NULL
    );
    CREATE INDEX readings_by_trial ON readings (trial_id, t_s);",
];

/// The version this build writes.
pub const LATEST: i32 = MIGRATIONS.len() as i32;
