# Adam, as in the thesis.
name: adam            # adam | adamw | sgd
learning_rate: 0.001
b1: 0.9
b2: 0.999
weight_decay: 0.0
schedule: constant    # constant | cosine | warmup_cosine
warmup_epochs: 1
