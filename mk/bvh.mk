# three.js for test/py/test_bvh_three.py (the BVH read by three.js's BVHLoader under
# Node): `make three` installs the tested version into $(BUILD)/node (not committed).
# Without it, and without Debian's blender, the BVH consumer tests skip with a message.
THREE_VERSION ?= 0.187.0
.PHONY: three
three: $(BUILD)/node/node_modules/three/package.json
$(BUILD)/node/node_modules/three/package.json:
	mkdir -p $(BUILD)/node
	cd $(BUILD)/node && npm install --no-audit --no-fund --silent three@$(THREE_VERSION)
