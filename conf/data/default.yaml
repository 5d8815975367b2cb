# Dataset in the Watch-n-Patch layout. root: the dataset folder ('' = the app's default data);
# scenes: which scenes to use (empty = all found).
root: ""
scenes: []
