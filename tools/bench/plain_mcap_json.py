"""The plain way to read a JSON MCAP, as a whole process: ``iter_messages`` + ``json.loads`` +
one pandas DataFrame per topic. The baseline of ``bench_startup``; imports nothing of flightlog.

    python tools/bench/plain_mcap_json.py RECORDING.mcap
"""

import json
import sys

import pandas as pd
from mcap.reader import make_reader


def main(path: str) -> None:
    rows: dict[str, list[dict]] = {}
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            record = json.loads(message.data)
            record["log_time"] = message.log_time
            rows.setdefault(channel.topic, []).append(record)
    frames = {topic: pd.DataFrame(records) for topic, records in rows.items()}
    print(sum(len(frame) for frame in frames.values()), "messages")


if __name__ == "__main__":
    main(sys.argv[1])
