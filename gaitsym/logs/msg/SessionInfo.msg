# Session metadata: published once, as the first message of a log.

int64 stamp_ns                  # session start, integer nanoseconds (same clock as the samples)
string session_id               # free-form identifier, e.g. "S03-T2"
string subject                  # subject code
string condition                # e.g. "NORMAL", "IMPAIRED", "ASSISTED"
string protocol_phase           # e.g. "S2-3"
string impaired_side            # "left", "right" or "" (unknown)
float64 body_mass_kg            # 0 when unknown
uint64 seed                     # seed of every random choice made during the session
string software_version         # gaitsym version that wrote the log
string mode                     # "live", "sim" or "replay"
string controller_config_toml   # the complete controller configuration, as TOML text
string notes                    # free text
