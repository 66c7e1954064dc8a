"""The trainer's metrics of a trained checkpoint on a dataset split, as JSON on standard output
(what `knack eval` gives for the exported model, to 1e-4; `knack_train.compare` checks it):

    python -m knack_train.score --checkpoint models/NAME.pt --data DATA [--split test]
"""
import argparse
import json

import torch

from .data import features_for, load_split
from .metrics import metrics
from .model import RuleNet
from .train import predict


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test", choices=["train", "val", "test"])
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    model = RuleNet.from_checkpoint(args.checkpoint)
    split = load_split(args.data, args.split, features_for(args.data, model.trajectory.mean.numel()))
    classes, values, confidences = predict(model, split)
    print(json.dumps(metrics(split.classes, split.values, classes, values, confidences), indent=2))


if __name__ == "__main__":
    main()
