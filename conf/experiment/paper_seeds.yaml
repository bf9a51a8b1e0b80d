# @package _global_
# The paper's 10 seeds as a sweep: python scripts/train.py -m experiment=paper_seeds [hydra/launcher=local_parallel]
hydra:
  sweeper:
    params:
      seed: 894492,101745,828267,782861,412907,219180,489237,584400,716014,734948
