"""``python -m pkm_gym.mjcf_builder [DIR]``: regenerate the committed models."""

from pkm_gym.mjcf_builder.files import main

if __name__ == "__main__":
    main()
