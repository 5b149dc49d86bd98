name: adamw
learning_rate: 0.001
b1: 0.9
b2: 0.999
weight_decay: 0.0001
schedule: warmup_cosine
warmup_epochs: 1
